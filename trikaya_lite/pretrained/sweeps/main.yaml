# The pretrained agents and learning logs of all four tasks (issue 8 §1) and the main rows of docs/RESULTS.md.
# Full -> pruning (Table 5.1 sparsity) -> Ticket -> Random Short, classroom budget, five seeds, numpy update path.
preset: classroom
tasks: [circular_track, planar_hit, planar_defend, iiwa_hit]
seeds: [0, 1, 2, 3, 4]
overrides: {update_backend: numpy}
out: trikaya_lite/pretrained/results/main
