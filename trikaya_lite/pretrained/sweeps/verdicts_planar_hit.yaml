# Issue 35's decisive re-run on Planar Hit: the protocol's score (protocol.yaml v1, heldout_score) on the preset
# issue 32 settled for this task (ATACOM at the physics rate, 50 epochs x 2,000 steps = 100k steps; the held-out
# check of docs/learning_hockey.md section 10), the recommended update path (auto).
# 27 seeds: the power analysis's n for 'Ticket > Random Short' at half the thesis's effect
# (python -m trikaya_lite.experiment.power). Seeds 1000-1026: no run ever trained or tuned on them.
preset: classroom
tasks: [planar_hit]
seeds: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010, 1011, 1012, 1013, 1014, 1015, 1016, 1017,
        1018, 1019, 1020, 1021, 1022, 1023, 1024, 1025, 1026]
overrides: {update_backend: auto, epochs: 50}
atacom_rate: physics
heldout_score: true
out: trikaya_lite/pretrained/results/verdicts_planar_hit
