# Section 5.7 (Hypothesis 1): the same pipeline without the constraint manifold, Table 5.4 sizes
# (Circular Track [200, 200], zeta 0.90). CSM on is the main sweep's cell.
preset: classroom
tasks: [circular_track, planar_hit]
seeds: [0, 1, 2, 3, 4]
csm: [false]
overrides: {update_backend: numpy}
out: trikaya_lite/pretrained/results/csm_off
