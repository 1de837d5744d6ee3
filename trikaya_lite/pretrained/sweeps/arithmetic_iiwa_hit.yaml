# Issue 35's arithmetic check of the decisive re-run verdicts_iiwa_hit.yaml: the same cell, seeds and protocol score on
# the other update path (torch; the re-run's 'auto' takes numpy for TD3).
# The two paths compute the same equations and round differently in the last bit; over thousands of updates that
# difference grows into different runs. The results page ('The arithmetic check') sets the verdicts of the two side
# by side once both have every seed; a claim whose verdict differs between them is named there.
preset: classroom
tasks: [iiwa_hit]
seeds: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009]
overrides: {update_backend: torch, epochs: 50, twin_critics: true, target_noise: 0.2, target_noise_clip: 0.5,
            policy_delay: 2}
atacom_rate: physics
heldout_score: true
out: trikaya_lite/pretrained/results/arithmetic_iiwa_hit
