# The main sweep again with update_backend 'auto' (docs/RESULTS.md, "How robust the verdicts are to arithmetic"):
# Full and IMP's rounds on numpy as in main.yaml (the same runs), Ticket and Random Short on the compiled update,
# the same equations rounded differently in the last float32 bit. benchmarks/sweep_time.py timed this grid.
preset: classroom
tasks: [circular_track, planar_hit, planar_defend, iiwa_hit]
seeds: [0, 1, 2, 3, 4]
overrides: {update_backend: auto}
out: trikaya_lite/pretrained/results/main_auto
