# Numbers the lectures' markdown states that their own code cells do not set (tests/test_lecture_claims.py).
# Each has exactly one source:
#   thesis:     a figure quoted from the thesis (fixed text: it cannot go stale; say where it stands)
#   value:      "module: expression", evaluated by the test; it must equal the number (``rel`` for rounding),
#               so a change of the setting the text describes fails the test until the text follows
#   convention: a fixed definition or a number of the text's own (an equation label, a value to try)
# A measured number never belongs here: render it from the run with display(Markdown(...)).

00_start_here:
  "3": {convention: "MuJoCo in 3-D (a word, not a figure)"}
  "7": {value: "trikaya_lite.tasks.iiwa_kinematics: len(IIWA14().q_max)"}

01_mdps_returns_bellman:
  "0.4": {value: "trikaya_lite.tasks.circular_track: CircularTrack().dt / (1 - CircularTrack().gamma)", rel: 0.001}
  "1.7": {value: "trikaya_lite.tasks.circular_track: (1 / 60) / (1 - CircularTrack().gamma)", rel: 0.03}

02_ddpg:
  "200,000": {value: "trikaya_lite.agents.ddpg: DDPGConfig().replay_capacity"}
  "0.99": {value: "trikaya_lite.agents.ddpg: DDPGConfig().gamma"}
  "0.4": {value: "trikaya_lite.tasks.circular_track: CircularTrack().dt / (1 - CircularTrack().gamma)", rel: 0.001}
  "3.15": {convention: "equation label (Eq. 3.15) in the summary table"}
  "3.43": {convention: "equation label (Eq. 3.43) in the summary table"}
  "32": {value: "trikaya_lite.fast.agents: AUTO_COMPILED_WIDTH"}

04_atacom:
  "11": {convention: "Algorithm 2.1 line numbers in the summary table"}
  "12": {convention: "Algorithm 2.1 line numbers in the summary table"}

05_pruning_lottery_tickets:
  "0.97": {convention: "a sparsity to try on the slider"}

06_trikaya_circular_track:
  "95": {value: "trikaya_lite.experiment.protocol: 100 * (1 - load_protocol().alpha)"}
  "90": {value: "trikaya_lite.experiment.protocol: 100 * (1 - 2 * load_protocol().alpha)"}
  "10": {value: "trikaya_lite.experiment.report: inspect.signature(moving_average).parameters['window'].default"}
  "1.5": {value: "trikaya_lite.course.returns: WHISKER"}
  "250": {value: "trikaya_lite.tasks.circular_track: 1 / CircularTrack().dt", rel: 1e-9}
  "0.4": {value: "trikaya_lite.tasks.circular_track: CircularTrack().dt / (1 - CircularTrack().gamma)", rel: 0.001}
  "21": {thesis: "Fig. 5.2 as the thesis reads it: the ticket's box median"}
  "17.8": {thesis: "Fig. 5.2 as the thesis reads it: Random Short's box median"}
  "99": {thesis: "Table 5.6, layer-size reduction of the [1, 1] ticket"}
  "186": {thesis: "Table 5.6, relative speed-up of the ticket"}
  "197": {thesis: "Table 5.6, relative speed-up of Random Short"}
  "7.4": {thesis: "Table 5.6, minutes per epoch for Full"}
  "15": {value: "trikaya_lite.experiment.presets: PRESETS['classroom']['epochs']"}
  "2,000": {value: "trikaya_lite.experiment.presets: PRESETS['classroom']['steps_per_epoch']"}

07_planar_hit_defend:
  "90": {value: "trikaya_lite.experiment.protocol: 100 * (1 - 2 * load_protocol().alpha)"}
  "3": {convention: "3-link planar arm, [3, 3] ticket (Table 5.1), 3 s Defend episodes (Table 5.9)"}
  "5": {thesis: "Table 5.1: Planar Defend's [5, 5] ticket"}
  "50": {value: "trikaya_lite.tasks.planar_hockey: -PlanarDefend.CONCEDE_PENALTY"}
  "150": {value: "trikaya_lite.tasks.planar_hockey: PlanarHit.GOAL_BONUS"}
  "9": {thesis: "Fig. 5.5 as the thesis reads it: Random Short's box median"}
  "55": {thesis: "Fig. 5.5: Full and ticket at the end of training"}
  "20": {thesis: "Fig. 5.5: Random Short's plateau"}
  "180": {thesis: "Table 5.8, relative speed-up of the ticket"}
  "95": {value: "trikaya_lite.experiment.stats: 100 * inspect.signature(bootstrap_ci).parameters['confidence'].default"}
  "190": {thesis: "Table 5.8, relative speed-up of Random Short"}
  "97": {thesis: "Table 5.8, model-size reduction"}
  "196": {thesis: "Table 5.10, relative speed-up of the ticket"}
  "204": {thesis: "Table 5.10, relative speed-up of Random Short"}
  "12345": {value: "trikaya_lite.experiment.train: RunSpec.eval_seed"}
  "12346": {value: "trikaya_lite.experiment.train: RunSpec.eval_seed + 1"}

08_iiwa_hit:
  "0.585": {value: "trikaya_lite.tasks.iiwa_kinematics: IIWA14().rod"}
  "0.36": {value: "trikaya_lite.tasks.iiwa_hit: IiwaHitModel.elbow_min"}
  "0.25": {value: "trikaya_lite.tasks.iiwa_hit: IiwaHitModel.wrist_min"}
  "38": {thesis: "Fig. 5.11 as the thesis reads it: Random Short's median"}
  "184": {thesis: "Table 5.12, relative speed-up of the ticket"}
  "192": {thesis: "Table 5.12, relative speed-up of Random Short"}
  "91": {thesis: "Table 5.12, model-size reduction"}

09_does_the_manifold_make_tickets:
  "100": {thesis: "Table 5.4: [100, 100] CSM-on networks"}
  "4": {thesis: "Table 5.4: the Circular Track's [4, 4] CSM-on ticket"}
  "200": {thesis: "Table 5.4: [200, 200] CSM-off network of the Circular Track"}
  "20": {thesis: "Table 5.4: [20, 20] CSM-off ticket of the Circular Track"}
  "3": {thesis: "Table 5.4: Planar Hit's [3, 3] CSM-on ticket"}
  "1024": {thesis: "Table 5.4: Planar Hit's [1024, 1024] CSM-off network"}
  "102": {thesis: "Table 5.4: Planar Hit's [102, 102] CSM-off ticket"}
  "0.4": {value: "trikaya_lite.tasks.circular_track: CircularTrack().dt / (1 - CircularTrack().gamma)", rel: 0.001}
  "95": {value: "trikaya_lite.experiment.stats: 100 * inspect.signature(bootstrap_ci).parameters['confidence'].default"}
  "80": {value: "trikaya_lite.experiment.protocol: 100 * load_protocol().power"}
  "0.8": {value: "trikaya_lite.experiment.protocol: load_protocol().power"}
  "2.4": {value: "trikaya_lite.experiment.stats: sd_upper_bound(1.0, 5, 0.95)", rel: 0.02}
  "2021": {convention: "the year of the rliable paper cited (Agarwal et al., 2021)"}
  "0.5": {convention: "the probability of improvement between two branches that do not differ"}
