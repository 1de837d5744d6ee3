# Appendix A: the same pipeline with SAC (twin critics, squashed Gaussian, learned temperature) instead of DDPG,
# on the three tasks the appendix shows. Torch update (SAC has no numpy path).
preset: classroom
tasks: [circular_track, planar_hit, iiwa_hit]
seeds: [0, 1, 2, 3, 4]
algorithm: [sac]
out: trikaya_lite/pretrained/results/sac
