# The sparsity slider (issue 8 §2): Ticket vs Random Short at several zeta; the Table 5.1 zeta is the main sweep's.
preset: classroom
tasks: [circular_track]
seeds: [0, 1, 2, 3, 4]
sparsities: [0.5, 0.8, 0.9, 0.95]
overrides: {update_backend: numpy}
out: trikaya_lite/pretrained/results/sparsity
