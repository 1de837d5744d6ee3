"""The per-epoch log: ``log.csv`` and ``log.jsonl`` with the same rows, one per epoch (epoch 0 included).

Columns: the metrics of Algorithm 4.2 / Section 5.1.3 (J, R, C_avg, C_max, C_dq_max), counters
and the last losses (all reproducible), then the machine columns listed in ``VOLATILE_COLUMNS``
(wall time per epoch, CPU load, peak memory), which differ from run to run. Floats are written
with ``repr`` so they read back bit-exactly. A row that cannot be written whole (a full disk) is taken back
from both files, and the error names the file.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import psutil

from .folders import read_regular, write_atomic

try:
    import resource
except ImportError:  # Windows
    resource = None

__all__ = ["COLUMNS", "SAC_COLUMNS", "VOLATILE_COLUMNS", "EpochLog", "ResourceMeter", "read_log"]

METRIC_COLUMNS = ("J", "R", "C_avg", "C_max", "C_dq_max")
COLUMNS = (
    "epoch",
    *METRIC_COLUMNS,
    "env_steps",
    "updates",
    "critic_loss",
    "actor_loss",
    "wall_time_s",
    "train_time_s",
    "eval_time_s",
    "cpu_percent",
    "system_cpu_percent",
    "peak_rss_mb",
)
# SAC runs add the entropy metric E (Section 5.1.3, absent for DDPG) and the temperature alpha (Appendix A)
SAC_COLUMNS = (
    "epoch",
    *METRIC_COLUMNS,
    "E",
    "env_steps",
    "updates",
    "critic_loss",
    "actor_loss",
    "alpha",
    "wall_time_s",
    "train_time_s",
    "eval_time_s",
    "cpu_percent",
    "system_cpu_percent",
    "peak_rss_mb",
)
LOG_LIMIT = 256 * 1024 * 1024
VOLATILE_COLUMNS = ("wall_time_s", "train_time_s", "eval_time_s", "cpu_percent", "system_cpu_percent", "peak_rss_mb")


def _cell(value) -> str:
    if value is None:
        return ""
    return repr(float(value)) if isinstance(value, float) else str(value)


class EpochLog:
    """Appends rows to ``<out>/log.csv`` and ``<out>/log.jsonl``; :meth:`rewrite` restores them on resume."""

    def __init__(self, out: str | Path, columns: tuple[str, ...] = COLUMNS):
        self.out, self.columns = Path(out), tuple(columns)
        self.csv_path, self.jsonl_path = self.out / "log.csv", self.out / "log.jsonl"

    def rewrite(self, rows: list[dict]) -> None:
        """Replace both files by exactly ``rows`` (those of the checkpoint resumed from).

        A file that already holds exactly these rows is left alone (its mtime too).
        """
        self.out.mkdir(parents=True, exist_ok=True)
        for path, text in (
            (self.csv_path, self._csv_header() + "".join(map(self._csv_line, rows))),
            (self.jsonl_path, "".join(map(self._json_line, rows))),
        ):
            if path.exists() and path.read_text() == text:
                continue
            write_atomic(path, text)

    def append(self, row: dict) -> None:
        """Append ``row`` to both files; if either write fails, both are cut back to where they ended."""
        if not self.csv_path.exists():
            self.rewrite([])
        ends = {path: path.stat().st_size if path.exists() else 0 for path in (self.csv_path, self.jsonl_path)}
        path = self.csv_path
        try:
            for path, line in ((self.csv_path, self._csv_line(row)), (self.jsonl_path, self._json_line(row))):
                with open(path, "a") as f:
                    f.write(line)
                    f.flush()
        except OSError as error:
            for written, size in ends.items():
                try:
                    os.truncate(written, size)
                except OSError:
                    pass
            raise ValueError(f"cannot write {path}: {error.strerror or error} (disk full or not writable?)") from None

    def _csv_header(self) -> str:
        return ",".join(self.columns) + "\n"

    def _csv_line(self, row: dict) -> str:
        return ",".join(_cell(row.get(c)) for c in self.columns) + "\n"

    def _json_line(self, row: dict) -> str:
        # log.jsonl alone also keeps the evaluation's outcome means (hit, goal, save rates; a dict, not a column)
        outcomes = {"outcomes": row["outcomes"]} if row.get("outcomes") else {}
        return json.dumps({c: row.get(c) for c in self.columns} | outcomes) + "\n"


def read_log(out: str | Path) -> list[dict]:
    """The rows of ``<out>/log.jsonl``."""
    path = Path(out) / "log.jsonl"
    text = read_regular(path, LOG_LIMIT, "log").decode()
    return [json.loads(line) for line in text.splitlines() if line.strip()]


class ResourceMeter:
    """Wall time, this process's CPU share, the machine's CPU load and peak memory over an interval."""

    def __init__(self):
        self.process = psutil.Process()
        psutil.cpu_percent(interval=None)
        self.start()

    def start(self) -> None:
        self.t0 = time.perf_counter()
        times = self.process.cpu_times()
        self.cpu0 = times.user + times.system
        psutil.cpu_percent(interval=None)

    def stop(self) -> dict:
        wall = time.perf_counter() - self.t0
        times = self.process.cpu_times()
        cpu = times.user + times.system - self.cpu0
        return {
            "wall_time_s": wall,
            "cpu_percent": 100.0 * cpu / wall if wall > 0 else 0.0,
            "system_cpu_percent": psutil.cpu_percent(interval=None),
            "peak_rss_mb": peak_rss_mb(),
        }


def peak_rss_mb() -> float:
    """Peak resident memory of this process in MB (ru_maxrss is kB on Linux, bytes on macOS)."""
    if resource is None:
        return psutil.Process().memory_info().rss / (1024 * 1024)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024 * 1024) if sys.platform == "darwin" else peak / 1024
