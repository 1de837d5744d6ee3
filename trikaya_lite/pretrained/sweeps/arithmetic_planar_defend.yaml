# Issue 35's arithmetic check of the decisive re-run verdicts_planar_defend.yaml: the same cell, seeds and protocol score on
# the other update path (numpy; the re-run's 'auto' takes numpy for Full and the compiled kernel for the small branches).
# The two paths compute the same equations and round differently in the last bit; over thousands of updates that
# difference grows into different runs. The results page ('The arithmetic check') sets the verdicts of the two side
# by side once both have every seed; a claim whose verdict differs between them is named there.
preset: classroom
tasks: [planar_defend]
seeds: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010, 1011, 1012, 1013, 1014, 1015, 1016, 1017,
        1018, 1019, 1020, 1021, 1022, 1023, 1024, 1025, 1026, 1027, 1028, 1029, 1030, 1031, 1032, 1033, 1034, 1035,
        1036, 1037, 1038, 1039, 1040, 1041, 1042, 1043, 1044, 1045, 1046, 1047, 1048, 1049, 1050, 1051, 1052, 1053,
        1054, 1055, 1056, 1057, 1058, 1059, 1060, 1061, 1062, 1063, 1064, 1065]
overrides: {update_backend: numpy}
atacom_rate: physics
heldout_score: true
out: trikaya_lite/pretrained/results/arithmetic_planar_defend
