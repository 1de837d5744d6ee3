# Discount study (docs/RESULTS.md): gamma 0.99 per 1/250 s step looks 0.4 s ahead on the Circular Track.
# gamma 0.998 per step is 0.99 per 1/50 s, the planar tasks' step: the same 2 s horizon in task time.
# Evaluation J still uses the task's gamma (0.99), so J stays comparable with the main sweep.
preset: classroom
tasks: [circular_track]
seeds: [0, 1, 2, 3, 4]
overrides: {update_backend: numpy, gamma: 0.998}
out: trikaya_lite/pretrained/results/gamma
