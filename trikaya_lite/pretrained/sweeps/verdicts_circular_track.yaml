# Issue 35's decisive re-run on the Circular Track: the protocol's score (protocol.yaml v1: the last 5 epochs'
# actors on 100 held-out start states, heldout_score) on the classroom preset that learns this task (issue 32),
# the update path the project recommends (auto: numpy for Full, the compiled kernel for the small branches).
# 18 seeds: the power analysis's n for 'Ticket > Random Short' at half the thesis's effect
# (python -m trikaya_lite.experiment.power). Seeds 1000-1017: no run ever trained or tuned on them.
preset: classroom
tasks: [circular_track]
seeds: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010, 1011, 1012, 1013, 1014, 1015, 1016, 1017]
overrides: {update_backend: auto}
heldout_score: true
out: trikaya_lite/pretrained/results/verdicts_circular_track
