# Table 5.2 as printed (issue 18 §2): 50 epochs x 5,000 steps, 25 test episodes, warm-up 5,000, on the two tasks
# whose thesis figures are quoted most (Circular Track, Planar Hit), all three branches, five seeds. The 'auto'
# update takes numpy's BLAS for Full and IMP's rounds ([100, 100]: 1.44 ms per update against the compiled loop's
# 1.60) and the compiled loop (fast/compiled_update.py: the numpy update's equations as one numba loop, equal to
# torch to 1e-6 per update) for the tickets and random short networks, 5-7x cheaper than numpy's there.
# Hours of compute: run it with --commit, which commits each finished (cell, seed) as it completes, so that a
# later session on a fresh machine resumes from the committed runs.
preset: thesis
tasks: [circular_track, planar_hit]
seeds: [0, 1, 2, 3, 4]
overrides: {update_backend: auto}
out: trikaya_lite/pretrained/results/thesis_budget
