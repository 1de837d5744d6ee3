# Issue 35's decisive re-run on IIWA Hit: the protocol's score (protocol.yaml v1, heldout_score) on the preset
# issue 32 settled for this task (ATACOM at the physics rate, 50 epochs x 2,000 steps = 100k steps, TD3's three
# changes to DDPG as train --td3 sets them, TD3_OPTIONS; docs/learning_hockey.md section 13), the recommended update
# path (auto, which is numpy for TD3). Every branch (Full, the IMP rounds, Ticket, Random Short) is TD3 alike.
# 10 seeds: the power analysis's n for 'Ticket > Random Short' at half the thesis's effect
# (python -m trikaya_lite.experiment.power). Seeds 1000-1009: no run ever trained or tuned on them.
preset: classroom
tasks: [iiwa_hit]
seeds: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009]
overrides: {update_backend: auto, epochs: 50, twin_critics: true, target_noise: 0.2, target_noise_clip: 0.5,
            policy_delay: 2}
atacom_rate: physics
heldout_score: true
out: trikaya_lite/pretrained/results/verdicts_iiwa_hit
