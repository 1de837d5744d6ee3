# Table 5.2 as printed (issue 18 §2): 50 epochs x 5,000 steps, 25 test episodes, warm-up 5,000, on the two tasks
# whose thesis figures are quoted most (Circular Track, Planar Hit), all three branches, five seeds, numpy update.
# Hours of compute: run it with --commit, which commits each finished (cell, seed) as it completes, so that a
# later session on a fresh machine resumes from the committed runs.
preset: thesis
tasks: [circular_track, planar_hit]
seeds: [0, 1, 2, 3, 4]
overrides: {update_backend: numpy}
out: trikaya_lite/pretrained/results/thesis_budget
