# Issue 35's decisive re-run on Planar Defend: the protocol's score (protocol.yaml v1, heldout_score) on the best
# preset measured for this task (issue 32: ATACOM at the physics rate, the classroom budget of 15 epochs x 2,000
# steps; Full does not reach half the goalkeeper at any budget up to the thesis's 250k, docs/learning_hockey.md
# section 11), the recommended update path (auto).
# 66 seeds: the power analysis's n for 'Ticket > Random Short' at half the thesis's effect
# (python -m trikaya_lite.experiment.power). Seeds 1000-1065: no run ever trained or tuned on them.
preset: classroom
tasks: [planar_defend]
seeds: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010, 1011, 1012, 1013, 1014, 1015, 1016, 1017,
        1018, 1019, 1020, 1021, 1022, 1023, 1024, 1025, 1026, 1027, 1028, 1029, 1030, 1031, 1032, 1033, 1034, 1035,
        1036, 1037, 1038, 1039, 1040, 1041, 1042, 1043, 1044, 1045, 1046, 1047, 1048, 1049, 1050, 1051, 1052, 1053,
        1054, 1055, 1056, 1057, 1058, 1059, 1060, 1061, 1062, 1063, 1064, 1065]
overrides: {update_backend: auto}
atacom_rate: physics
heldout_score: true
out: trikaya_lite/pretrained/results/verdicts_planar_defend
