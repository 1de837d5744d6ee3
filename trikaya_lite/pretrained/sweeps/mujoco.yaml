# The main sweep's cells on the MuJoCo engine (issue 18 §3, "which engine"), three seeds per task, so that the
# two backends' agreement on learning is measured rather than assumed. Compare with main.yaml's rows.
preset: classroom
tasks: [circular_track, planar_hit, planar_defend, iiwa_hit]
seeds: [0, 1, 2]
backend: mujoco
overrides: {update_backend: numpy}
out: trikaya_lite/pretrained/results/mujoco
