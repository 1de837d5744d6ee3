# Held-out protocol of issue 32, written before any tuning. Development never trains on these seeds nor
# scores on these start states; they are read once, by `final_check.py`, for the final table.
training_seeds: [101, 102, 103, 104, 105]
evaluation:
  episodes: 100                # start states reset(seed=9_000_000 + i), i = 0 .. 99
  first_seed: 9000000          # evaluate(env, policy, 100, seed=9000000)
score: "mean J of the last 5 epochs' actors (keep_last_actors=5) on the 100 held-out start states"
development:
  training_seeds: [0, 1, 2, 3, 4]
  evaluation: {episodes: 30, first_seed: 777}   # reset(seed=777 + i)
  # training's own per-epoch evaluation stays on reset(seed=12345 + i) (RunSpec.eval_seed)
targets:                       # issue 32, part 3, each on >= 4 of 5 training seeds
  planar_hit: "score >= 0.6 x striker's J on the same 100 states"
  planar_defend: "score >= 0.5 x goalkeeper's J"
  iiwa_hit: "score >= 0.5 x striker's J"
  steady: "score >= 0.8 x the run's best epoch J (training evaluation)"
  safe: "CSM on: episodes ending off the table / at a joint limit <= the scripted policy's; C_max within the stated bound"
