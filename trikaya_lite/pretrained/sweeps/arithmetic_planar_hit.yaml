# Issue 35's arithmetic check of the decisive re-run verdicts_planar_hit.yaml: the same cell, seeds and protocol score on
# the other update path (numpy; the re-run's 'auto' takes numpy for Full and the compiled kernel for the small branches).
# The two paths compute the same equations and round differently in the last bit; over thousands of updates that
# difference grows into different runs. The results page ('The arithmetic check') sets the verdicts of the two side
# by side once both have every seed; a claim whose verdict differs between them is named there.
preset: classroom
tasks: [planar_hit]
seeds: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010, 1011, 1012, 1013, 1014, 1015, 1016, 1017,
        1018, 1019, 1020, 1021, 1022, 1023, 1024, 1025, 1026]
overrides: {update_backend: numpy, epochs: 50}
atacom_rate: physics
heldout_score: true
out: trikaya_lite/pretrained/results/arithmetic_planar_hit
