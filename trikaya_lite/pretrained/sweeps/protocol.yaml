# The evaluation protocol of the decisive re-runs (issue 35), fixed before them: how a run is scored, which
# claims of Chapter 5 are tested, on which metric, against which margin, at which alpha, corrected within which
# family. docs/protocol.md explains every key; trikaya_lite/experiment/protocol.py loads and validates this file
# (python -m trikaya_lite.experiment.protocol prints it resolved); the results page and the power analysis read
# it, so none of these numbers is typed anywhere else. A change is a new version: bump `version`.
version: 1

score:
  # The score of a run: the mean, over its last k epochs' agents, of each agent's evaluation on the held-out
  # start states below. Training evaluates on reset(seed=eval_seed + i), eval_seed 12345, i < episodes_per_test
  # (at most 25); the held-out states are reset(seed=start_seed + i), i < episodes, disjoint from those.
  last_k: 5
  episodes: 100
  start_seed: 54321
  metrics: [J, R, C_max, outcomes]   # outcomes: the task's hit / goal / save rates (metrics.outcome_means)
  learning_curve_only: [best_J]      # read off learning curves, never a claim metric

alpha: 0.05            # two-sided for 'greater' claims; each one-sided test of TOST / non-inferiority at alpha
power: 0.80            # the power the seed counts are sized for (python -m trikaya_lite.experiment.power)
sd_confidence: 0.95    # the power analysis uses the chi-square upper confidence bound of the pilot SD at this level
min_seeds: 3           # below it no verdict is given
bootstrap_min_n: 10    # BCa bootstrap intervals only from this many seeds on (below: the t interval alone)
correction: holm       # Holm's step-down correction of the p-values within each family

# Each task's J range for margins and normalised scores: zero policy = 0, scripted policy = 1 (its reference
# policies, scored on the same start states as the agents).
scripted:
  circular_track: tracker
  planar_hit: striker
  planar_defend: goalkeeper
  iiwa_hit: striker

parity_margin: 0.10    # 'on par' means within 10 % of the task's zero-to-scripted J range, either way
c_max_margin: 0.01     # 'Ticket's C_max not above Full's': not more than 0.01 above (constraint units, C > 0 violates)

# The claims of Chapter 5. kind: greater (a - b > 0, two-sided t test; the thesis's delta is the effect the seeds
# are sized for), parity (TOST: |a - b| < margin), noninferior (a - b < margin, one-sided). thesis_delta: where the
# thesis's effect is read, from the THESIS constants of experiment/results.py (the first source a task has), or
# null when the thesis gives no number. family: the claims corrected together.
claims:
  ticket_beats_short:
    label: "Ticket > Random Short"
    where: "Secs. 5.3-5.6, Figs. 5.2, 5.5, 5.8, 5.11"
    metric: J
    a: ticket
    b: random_short
    kind: greater
    thesis_delta: [median_J, max_J]
    family: chapter_5
  ticket_on_par_with_full:
    label: "Ticket on par with Full"
    where: "Secs. 5.3-5.6"
    metric: J
    a: ticket
    b: full
    kind: parity
    thesis_delta: null
    family: chapter_5
  ticket_c_max_not_above_full:
    label: "Ticket's C_max not above Full's"
    where: "Figs. 5.3, 5.6, 5.9, 5.12"
    metric: C_max
    a: ticket
    b: full
    kind: noninferior
    thesis_delta: null
    family: chapter_5
  ticket_plateaus_first:
    label: "Ticket plateaus before Full (sample efficiency)"
    where: "Sec. 5.2.1.1"
    metric: plateau_epoch
    a: full
    b: ticket
    kind: greater
    thesis_delta: null
    family: chapter_5
  hypothesis_1:
    label: "Hypothesis 1: a larger Full - Ticket gap without CSM"
    where: "Sec. 5.7, Figs. 5.14-5.15 (Circular Track, Planar Defend), Table 5.4 (Circular Track, Planar Hit)"
    metric: J
    a: csm_off_gap
    b: csm_on_gap
    kind: greater
    thesis_delta: csm_off_full_gain   # without CSM the ticket stays at its initial J while Full learns
    family: hypothesis_1
    tasks: [circular_track, planar_defend, planar_hit]

tasks: [circular_track, planar_hit, planar_defend, iiwa_hit]

budget:
  # what the seed counts may cost: cells above it get the largest affordable n and its minimum detectable effect
  hours: 6
  workers: 2
