"""The thesis's Chapter 5 numbers that the results page and the protocol compare with, each quoted with its table or
section: the only constants of the analysis (:mod:`.results` lays them out, :mod:`.protocol` reads its effects)."""

from __future__ import annotations

__all__ = ["THESIS"]

# The thesis's numbers (Chapter 5): box-plot medians of J, maxima, minutes per epoch (Tables 5.6-5.12).
THESIS = {
    "circular_track": {
        "median_J": {"ticket": 21.0, "random_short": 17.8},
        "max_J": {},
        "minutes_per_epoch": {"full": 7.4, "random_short": 2.5, "ticket": 2.6},
        "speed_up": {"random_short": 197, "ticket": 186},
        "size_reduction": 99,
        "total_time": {"full": "6 h 12 m", "random_short": "2 h 05 m", "ticket": "2 h 10 m"},
        "cpu_load": {"full": 86, "random_short": 78, "ticket": 79},
        "where": "Sec. 5.3, Fig. 5.2, Table 5.6",
    },
    "planar_hit": {
        "median_J": {"ticket": 40.0, "random_short": 9.0},
        "max_J": {"ticket": 77.2, "random_short": 35.0},
        "minutes_per_epoch": {"full": 12.9, "random_short": 4.4, "ticket": 4.8},
        "speed_up": {"random_short": 190, "ticket": 180},
        "size_reduction": 97,
        "total_time": {"full": "10 h 48 m", "random_short": "3 h 45 m", "ticket": "4 h 05 m"},
        "cpu_load": {"full": 88, "random_short": 82, "ticket": 83},
        "where": "Sec. 5.4, Fig. 5.5, Table 5.8",
    },
    "planar_defend": {
        "median_J": {"ticket": 52.0, "random_short": 30.0},
        "max_J": {"ticket": 74.68, "full": 79.99, "random_short": 39.91},
        "minutes_per_epoch": {"full": 14.0, "random_short": 4.9, "ticket": 5.1},
        "speed_up": {"random_short": 204, "ticket": 196},
        "size_reduction": 95,
        "total_time": {"full": "11 h 45 m", "random_short": "4 h 15 m", "ticket": "4 h 30 m"},
        "cpu_load": {"full": 85, "random_short": 78, "ticket": 79},
        "where": "Sec. 5.5, Fig. 5.8, Table 5.10",
    },
    "iiwa_hit": {
        "median_J": {"random_short": 38.0},
        "max_J": {"ticket": 89.57, "full": 89.48, "random_short": 40.79},
        "minutes_per_epoch": {"full": 26.4, "random_short": 9.0, "ticket": 9.2},
        "speed_up": {"random_short": 192, "ticket": 184},
        "size_reduction": 91,
        "total_time": {"full": "22 h 07 m", "random_short": "7 h 30 m", "ticket": "7 h 45 m"},
        "cpu_load": {"full": 89, "random_short": 82, "ticket": 83},
        "where": "Sec. 5.6, Fig. 5.11, Table 5.12",
    },
}
