# Table 5.1 read literally: Algorithm 4.4 builds the ticket agent Omega(pi, Q) at the ticket's hidden size, so the
# critic is pruned (by its own row scores) to the actor's size too; the main sweep keeps a [100, 100] critic.
# The Full branch is the main sweep's (same seeds, budget and backend): copy trikaya_lite/pretrained/results/main/<cell>/seed_k/full
# (with its checkpoints) to trikaya_lite/pretrained/results/prune_critic/<cell>_critic-pruned/seed_k/full first to skip retraining it.
preset: classroom
tasks: [circular_track, planar_hit, planar_defend, iiwa_hit]
seeds: [0, 1, 2, 3, 4]
overrides: {update_backend: numpy}
prune_critic: true
out: trikaya_lite/pretrained/results/prune_critic
