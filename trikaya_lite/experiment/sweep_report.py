"""A sweep's reports: ``sweep_summary.json`` / ``.md`` and each cell's pipeline report (docs/sweeps.md).

A cell report (:func:`~trikaya_lite.experiment.report.write_report`) covers the cell's complete seeds and is
rewritten when more are complete; with ``commit``, every report on disk is committed if git does not hold it
as it is (rewritten now, or left uncommitted by a stopped invocation).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from .analysis import BRANCH_LABELS
from .folders import write_atomic
from .pipeline import _write_json
from .sweep_records import commit_paths, run_is_complete

__all__ = ["markdown", "write_cell_reports", "write_summary"]


def write_summary(out: Path, summary: dict) -> None:
    """``sweep_summary.json`` and ``sweep_summary.md``, each written whole or not at all."""
    _write_json(out / "sweep_summary.json", summary)
    write_atomic(out / "sweep_summary.md", markdown(summary))


def write_cell_reports(out: Path, cells: dict, records, log) -> None:
    """Each cell's pipeline report over its complete seeds, if stale; then committed through ``records``."""
    from .report import write_report

    for name, spec in cells.items():
        done_seeds = tuple(s for s in spec.seeds if run_is_complete(spec, out / name, s))
        if done_seeds and _report_stale(out / name, done_seeds):
            try:
                write_report(out / name, replace(spec, seeds=done_seeds))
            except ValueError as error:  # e.g. no seed's checkpoints here: the other cells' reports still come
                log(f"report of {name} not written: {error}")
                continue
        if done_seeds and (out / name / "summary.json").exists():  # rewritten now, or left uncommitted before
            records.commit(commit_paths(out, name), f"sweep {out.name}: {name} report")


def _report_stale(cell_dir: Path, seeds: tuple = ()) -> bool:
    """True unless the cell's ``summary.json`` covers ``seeds`` and is newer than its ``pipeline.json`` and logs."""
    report = cell_dir / "summary.json"
    if not report.exists():
        return True
    if seeds and tuple(json.loads(report.read_text())["spec"]["seeds"]) != tuple(seeds):
        return True  # written for other seeds (e.g. before more of them completed, or on another machine)
    inputs = [cell_dir / "pipeline.json", *cell_dir.glob("seed_*/*/log.jsonl")]
    return report.stat().st_mtime_ns < max(p.stat().st_mtime_ns for p in inputs)


def markdown(summary: dict) -> str:
    """``sweep_summary.md``: one table of final J per cell and branch, then P(Ticket > Short)."""
    lines = [
        "# Sweep summary",
        "",
        (
            f"Preset `{summary['sweep']['preset']}`, backend `{summary['sweep']['backend']}`, seeds "
            f"{summary['sweep']['seeds']}. Final J = J of the last epoch's evaluation, over the complete seeds; "
            "CI = percentile bootstrap 95 % interval of the mean (too narrow below about five seeds; "
            "see docs/sweeps.md)."
        ),
        "",
        (
            "| cell | branch | seeds | final J median [IQR] | IQM | mean | 95 % CI of mean | final R median | "
            "C_max median |"
        ),
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, cell in summary["cells"].items():
        if not cell["branches"]:
            lines.append(f"| {name} | (no complete seed) | 0 | | | | | | |")
        for branch, r in cell["branches"].items():
            lo, hi = r["ci95_mean"]
            lines.append(
                f"| {name} | {BRANCH_LABELS[branch]} | {r['n']} | {r['median']:.2f} [{r['iqr']:.2f}] | "
                f"{r['iqm']:.2f} | {r['mean']:.2f} | [{lo:.2f}, {hi:.2f}] | {r['final_R_median']:.1f} | "
                f"{r['final_C_max_median']:.2e} |"
            )
    lines += [
        "",
        "Probability that the Ticket beats Random Short (final J):",
        "",
        "| cell | all seed pairs | paired seeds | bootstrap of the mean |",
        "|---|---|---|---|",
    ]
    for name, cell in summary["cells"].items():
        p = cell.get("p_ticket_beats_short")
        if p:
            lines.append(f"| {name} | {p['pairs']:.2f} | {p['paired_seeds']:.2f} | {p['bootstrap']:.2f} |")
    if summary.get("failed"):
        lines += ["", "Failed runs (rerun the sweep to resume them):", ""]
        lines += [f"- {key}: {message}" for key, message in summary["failed"].items()]
    return "\n".join(lines) + "\n"
