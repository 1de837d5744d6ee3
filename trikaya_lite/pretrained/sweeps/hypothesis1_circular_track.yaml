# Issue 35's Hypothesis 1 re-run on the Circular Track (Sec. 5.7): the same pipeline with the constraint manifold
# and without it (Table 5.4 sizes without: [200, 200], zeta 0.90), both scored by the protocol (protocol.yaml v1:
# the last 5 epochs' actors on 100 held-out start states, heldout_score), so that Welch's t on the two Full - Ticket
# gaps compares runs scored alike. 46 seeds per cell: the power analysis's n for half of Full's gain without CSM
# is 51, over the protocol's 6 h budget on 2 workers, and 46 is the largest that fits (minimum detectable effect
# 5.93; python -m trikaya_lite.experiment.power). Seeds 2000-2045: no run ever trained or tuned on them.
preset: classroom
tasks: [circular_track]
csm: [true, false]
seeds: [2000, 2001, 2002, 2003, 2004, 2005, 2006, 2007, 2008, 2009, 2010, 2011, 2012, 2013, 2014, 2015, 2016, 2017,
        2018, 2019, 2020, 2021, 2022, 2023, 2024, 2025, 2026, 2027, 2028, 2029, 2030, 2031, 2032, 2033, 2034, 2035,
        2036, 2037, 2038, 2039, 2040, 2041, 2042, 2043, 2044, 2045]
overrides: {update_backend: auto}
heldout_score: true
out: trikaya_lite/pretrained/results/hypothesis1_circular_track
