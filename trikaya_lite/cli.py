"""The command line: ``python -m trikaya_lite <command> ...`` (the headless main job).

    python -m trikaya_lite train --task circular_track --backend pymunk --hidden 100 100 \\
        --preset classroom --seed 0 --out runs/circ_full

Each command is a pair (add its arguments, run it) in ``COMMANDS``; later commands (pipeline,
sweep, export, grade) register themselves there the same way. A run killed at any moment and
restarted with the same command resumes from its last complete epoch. Bad arguments print one
line and exit with status 2.
"""

from __future__ import annotations

import argparse
import sys
from typing import Callable

from .argtypes import number_between

__all__ = ["main", "build_parser", "COMMANDS"]


class OneLineErrors(argparse.ArgumentParser):
    """An ArgumentParser whose errors are a single line: ``trikaya train: error: ...``."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _number(kind, accept, what: str) -> Callable[[str], float]:
    """An argparse type: ``kind(text)`` that ``accept`` admits, else a one-line error naming the text."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not accept(value):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value

    return parse


def _path(text: str) -> str:
    """An argparse type for --out: an empty name would write a whole run into the current directory."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a path, got {text!r}")
    return text


_positive_int = _number(int, lambda v: v >= 1, "a positive integer")
_non_negative_int = _number(int, lambda v: v >= 0, "an integer >= 0")
_positive_float = _number(float, lambda v: 0 < v < float("inf"), "a positive finite number")


# ---------------------------------------------------------------------- train
def add_train_arguments(p: argparse.ArgumentParser) -> None:
    from .experiment.presets import PRESETS
    from .tasks import BACKENDS, TASKS

    p.add_argument("--task", default="circular_track", choices=sorted(TASKS), help="task (default: %(default)s)")
    p.add_argument("--backend", default="pymunk", choices=BACKENDS, help="physics engine (default: %(default)s)")
    p.add_argument(
        "--atacom-rate",
        default="control",
        choices=("control", "physics"),
        help="ATACOM once per control period (default, the thesis) or at every physics substep with alpha held "
        "(hockey tasks; as the reference code; docs/learning_hockey.md section 8)",
    )
    p.add_argument(
        "--algo",
        default="ddpg",
        choices=("ddpg", "sac"),
        help="DDPG (default) or SAC (thesis Appendix A; logs the entropy E and the temperature)",
    )
    p.add_argument(
        "--no-csm", dest="csm", action="store_false", help="train without ATACOM (ambient actions, Section 5.7)"
    )
    p.add_argument(
        "--hidden",
        nargs=2,
        type=_positive_int,
        metavar=("N1", "N2"),
        help="hidden sizes of the actor (and critic); default: the preset's, 100 100",
    )
    p.add_argument(
        "--critic-hidden",
        nargs=2,
        type=_positive_int,
        metavar=("N1", "N2"),
        help="hidden sizes of the critic if different from --hidden",
    )
    p.add_argument(
        "--preset",
        default="classroom",
        choices=sorted(PRESETS),
        help="budget: thesis (Tables 5.2/5.3), classroom (minutes), test (seconds); default %(default)s",
    )
    p.add_argument("--seed", type=_non_negative_int, default=0, help="seed of agent, noise and training env")
    p.add_argument(
        "--seeds",
        nargs="+",
        type=_non_negative_int,
        metavar="S",
        help="several seeds instead of --seed: one run each in OUT/seed_<S>, one after another",
    )
    p.add_argument(
        "--lockstep",
        action="store_true",
        help="train the --seeds together in one process, networks batched (numpy or compiled update; "
        "the same results as separate runs with the same --update-backend)",
    )
    p.add_argument(
        "--eval-seed",
        type=_non_negative_int,
        default=12345,
        help="evaluation episode i starts from reset(seed=eval_seed + i) (default %(default)s)",
    )
    p.add_argument(
        "--out", required=True, type=_path, help="run directory: logs, checkpoints; an existing run there resumes"
    )
    p.add_argument("--epochs", type=_non_negative_int, help="override the preset's number of epochs")
    p.add_argument("--steps-per-epoch", type=_positive_int, help="override the preset's steps per epoch")
    p.add_argument("--episodes-per-test", type=_positive_int, help="override the preset's evaluation episodes")
    p.add_argument("--warmup", type=_non_negative_int, help="override the replay warm-up size")
    p.add_argument("--lr", type=_positive_float, help="actor and critic learning rate (Table 5.2: 5e-3, 1e-3, 5e-4)")
    p.add_argument("--actor-lr", type=_positive_float, help="actor learning rate (overrides --lr)")
    p.add_argument("--critic-lr", type=_positive_float, help="critic learning rate (overrides --lr)")
    p.add_argument("--tau", type=_positive_float, help="soft-update coefficient (Table 5.2: 1e-3)")
    p.add_argument(
        "--preactivation-penalty",
        type=float,
        metavar="LAMBDA",
        help="lambda * mean z^2 on the actor's pre-tanh output (not in Table 5.2; classroom 1e-3)",
    )
    p.add_argument(
        "--actor-delay",
        type=_non_negative_int,
        metavar="UPDATES",
        help="critic-only updates before the actor's first step (not in Table 5.2; default 0)",
    )
    p.add_argument(
        "--reward-scale",
        type=_positive_float,
        metavar="S",
        help="multiply the rewards stored in the replay buffer by S (not in Table 5.2; default 1); J is unscaled",
    )
    _add_td3_argument(p)
    p.add_argument(
        "--average-actors",
        type=_positive_int,
        metavar="W",
        help="evaluate, save as best and keep the weight mean of the last W epochs' actors instead of the epoch's "
        "own (not in the thesis; default 1; learning is unchanged; docs/learning_hockey.md section 15)",
    )
    p.add_argument("--noise", choices=("gaussian", "ou"), help="exploration noise (default gaussian, sigma 0.2)")
    p.add_argument("--sigma", type=float, help="exploration noise sigma (Table 5.2: 0.2)")
    p.add_argument(
        "--update-backend",
        choices=("torch", "numpy", "compiled", "auto"),
        help="implementation of the DDPG update: auto (default: compiled for small networks, numpy "
        "for large), torch (autograd, the reference: agents/ddpg.py), numpy (analytic gradients, "
        "same result to ~1e-6, much faster for small networks) or compiled (the numpy update as "
        "one numba loop: fastest for tiny tickets)",
    )
    p.add_argument("--threads", type=_positive_int, default=1, help="torch threads (default %(default)s)")
    p.add_argument("--overwrite", action="store_true", help="delete an existing run in --out and start afresh")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def _add_td3_argument(p: argparse.ArgumentParser) -> None:
    """``--td3`` of ``train`` and ``pipeline`` (:func:`_td3_options` reads it)."""
    p.add_argument(
        "--td3",
        action="store_true",
        help="DDPG with TD3's three changes (Fujimoto et al. 2018; not in the thesis): twin critics, target "
        "noise 0.2 clipped at 0.5, the actor every second update (torch or numpy update; "
        "docs/learning_hockey.md section 13)",
    )


def _td3_options(args: argparse.Namespace) -> dict:
    """``--td3``: TD3's settings (:data:`~trikaya_lite.agents.ddpg.TD3_OPTIONS`) as config overrides; DDPG's only."""
    if not getattr(args, "td3", False):
        return {}
    if args.algo != "ddpg":
        raise ValueError(f"--td3 changes DDPG; it does not apply to --algo {args.algo}")
    from .agents.ddpg import TD3_OPTIONS

    return dict(TD3_OPTIONS)


def run_train(args: argparse.Namespace) -> int:
    import torch

    from .experiment import train
    from .experiment.train import config_for

    torch.set_num_threads(args.threads)
    config = config_for(
        args.algo,
        args.preset,
        hidden=tuple(args.hidden) if args.hidden else None,
        critic_hidden=tuple(args.critic_hidden) if args.critic_hidden else None,
        epochs=args.epochs,
        steps_per_epoch=args.steps_per_epoch,
        episodes_per_test=args.episodes_per_test,
        warmup=args.warmup,
        actor_lr=args.actor_lr or args.lr,
        critic_lr=args.critic_lr or args.lr,
        tau=args.tau,
        noise=args.noise,
        noise_sigma=args.sigma,
        preactivation_penalty=args.preactivation_penalty,
        actor_delay=args.actor_delay,
        reward_scale=args.reward_scale,
        policy_average_epochs=args.average_actors,
        update_backend=args.update_backend,
        **_td3_options(args),
    )
    if args.seeds or args.lockstep:
        return _train_seeds(args, config)
    result = train(
        config,
        args.out,
        task=args.task,
        backend=args.backend,
        csm=args.csm,
        seed=args.seed,
        eval_seed=args.eval_seed,
        quiet=args.quiet,
        overwrite=args.overwrite,
        atacom_rate=args.atacom_rate,
    )
    best, final = result.best, result.final
    print(
        f"done: {len(result.history) - 1} epochs in {args.out}; final J {final['J']:.2f} R {final['R']:.1f} "
        f"C_max {final['C_max']:.2e}; best J {best['J']:.2f} at epoch {best['epoch']}"
    )
    return 0


def _train_seeds(args: argparse.Namespace, config) -> int:
    """--seeds: one run per seed in OUT/seed_<S>, one after another, or all at once with --lockstep."""
    from pathlib import Path

    from .experiment import train
    from .experiment.lockstep import check_seeds, train_lockstep

    if not args.seeds:
        raise ValueError("--lockstep needs --seeds S [S ...]: the seeds to train together")
    seeds = check_seeds(args.seeds)
    options = {
        "task": args.task,
        "backend": args.backend,
        "csm": args.csm,
        "eval_seed": args.eval_seed,
        "quiet": args.quiet,
        "overwrite": args.overwrite,
        "atacom_rate": args.atacom_rate,
    }
    if args.lockstep:
        if getattr(args, "algo", "ddpg") != "ddpg":
            raise ValueError(f"--lockstep supports DDPG only, got --algo {args.algo}")
        results = train_lockstep(config, args.out, seeds, **options)
    else:
        results = {seed: train(config, Path(args.out) / f"seed_{seed}", seed=seed, **options) for seed in seeds}
    for seed, result in results.items():
        best, final = result.best, result.final
        print(
            f"done: seed {seed}, {len(result.history) - 1} epochs in {result.out}; final J {final['J']:.2f} "
            f"R {final['R']:.1f} C_max {final['C_max']:.2e}; best J {best['J']:.2f} at epoch {best['epoch']}"
        )
    return 0


# ---------------------------------------------------------------------- pipeline
def add_pipeline_arguments(p: argparse.ArgumentParser) -> None:
    from .experiment.presets import PRESETS
    from .tasks import BACKENDS, TASKS

    p.add_argument("--task", default="circular_track", choices=sorted(TASKS), help="task (default: %(default)s)")
    p.add_argument("--backend", default="pymunk", choices=BACKENDS, help="physics engine (default: %(default)s)")
    p.add_argument(
        "--atacom-rate",
        default="control",
        choices=("control", "physics"),
        help="ATACOM once per control period (default, the thesis) or at every physics substep with alpha held "
        "(hockey tasks; as the reference code; docs/learning_hockey.md section 8)",
    )
    p.add_argument(
        "--no-csm",
        dest="csm",
        action="store_false",
        help="the unconstrained variant; sizes default to Table 5.4 (Section 5.7)",
    )
    p.add_argument(
        "--hidden",
        nargs=2,
        type=_positive_int,
        metavar=("N1", "N2"),
        help="full hidden sizes (default: Table 5.1, or Table 5.4 with --no-csm)",
    )
    p.add_argument(
        "--sparsity",
        type=number_between("sparsity", 0.0, 1.0),
        metavar="ZETA",
        help="target sparsity (default: Table 5.1 / 5.4)",
    )
    p.add_argument("--method", choices=("osmp", "imp"), help="OSMP (default for the Circular Track) or IMP")
    p.add_argument("--rounds", type=_positive_int, default=3, help="IMP rounds R (default %(default)s)")
    p.add_argument("--epochs-between", type=_non_negative_int, default=1, help="IMP epochs K between prunes")
    p.add_argument("--prune-critic", action="store_true", help="prune the critic too (default: actor only)")
    p.add_argument(
        "--algo",
        default="ddpg",
        choices=("ddpg", "sac"),
        help="DDPG (default) or SAC (Appendix A; --prune-critic prunes both twin critics)",
    )
    p.add_argument(
        "--update-backend",
        choices=("torch", "numpy", "compiled", "auto"),
        help="DDPG update: auto (default: compiled for tickets, numpy for Full), torch (the reference), "
        "numpy (much cheaper for tiny tickets) or compiled (one numba loop: cheaper still)",
    )
    _add_td3_argument(p)
    p.add_argument("--seeds", nargs="+", type=_non_negative_int, default=[0], help="seeds (default 0)")
    p.add_argument(
        "--lockstep",
        action="store_true",
        help="train each branch's seeds together in one process (DDPG, numpy or compiled update); "
        "the same folders and numbers as without",
    )
    p.add_argument(
        "--heldout-score",
        action="store_true",
        help="also score each branch by the protocol (docs/protocol.md): its last k epochs' actors on the "
        "held-out start states, in <branch>/score.json (not with --lockstep)",
    )
    p.add_argument("--preset", default="classroom", choices=sorted(PRESETS), help="budget (default %(default)s)")
    p.add_argument("--threads", type=_positive_int, default=1, help="torch threads (default %(default)s)")
    p.add_argument("--out", required=True, type=_path, help="results folder; an interrupted pipeline there resumes")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def run_pipeline_command(args: argparse.Namespace) -> int:
    import torch

    from .experiment.pipeline import PipelineSpec, run_pipeline

    torch.set_num_threads(args.threads)
    backend = args.update_backend
    spec = PipelineSpec(
        task=args.task,
        backend=args.backend,
        csm=args.csm,
        preset=args.preset,
        hidden=tuple(args.hidden) if args.hidden else None,
        sparsity=args.sparsity,
        method=args.method,
        rounds=args.rounds,
        epochs_between=args.epochs_between,
        prune_critic=args.prune_critic,
        seeds=tuple(args.seeds),
        algo=args.algo,
        overrides={**({"update_backend": backend} if backend else {}), **_td3_options(args)},
        atacom_rate=args.atacom_rate,
        heldout_score=args.heldout_score,
    )
    summary = run_pipeline(spec, args.out, quiet=args.quiet, lockstep=args.lockstep)
    print(summary["verdict"])
    print(f"summary: {args.out}/summary.md, figures: {args.out}/figures/")
    return 0


# ---------------------------------------------------------------------- sweep
def add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "sweep_file",
        metavar="SWEEP_FILE",
        help="the grid as YAML or JSON: preset, tasks, seeds, sparsities, csm, backend, out (docs/sweeps.md)",
    )
    p.add_argument(
        "--workers",
        type=_positive_int,
        help="local worker processes, one (cell, seed) run each, or one cell with the sweep key "
        "lockstep (default: one per core)",
    )
    p.add_argument(
        "--ray",
        metavar="auto|ADDRESS",
        help="submit the runs as Ray tasks to a Ray cluster instead; each node trains on its own disk and hands "
        "the records back (needs Ray installed; docs/sweeps.md)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument(
        "--commit",
        action="store_true",
        help="git-commit each finished run's logs and pruning result as it completes (docs/sweeps.md)",
    )
    p.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: bring the cell reports (over their complete seeds) and the summary up to date",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="run nothing: print the plan, per cell the runs to do and their expected wall time on "
        "--workers from the committed runs' costs (experiment/planner.py)",
    )


def run_sweep_command(args: argparse.Namespace) -> int:
    from .experiment.sweep import load_sweep, run_sweep

    if args.dry_run:
        from .experiment.planner import print_plan

        return print_plan(args.sweep_file, args.workers)
    sweep = load_sweep(args.sweep_file)
    summary = run_sweep(
        sweep, workers=args.workers, ray=args.ray, quiet=args.quiet, commit=args.commit, report_only=args.report_only
    )
    runs = summary["runs"]
    print(
        f"sweep: {runs['ran']} run(s) done, {runs['skipped']} already complete, {runs['failed']} failed; "
        f"summary: {sweep.out}/sweep_summary.md"
    )
    unsaved = summary.get("commit_failed")
    if unsaved:
        print(
            f"trikaya sweep: error: {len(unsaved)} commit(s) failed, first {unsaved[0]}; the records are complete "
            f"on disk, and the next `sweep --commit` commits them",
            file=sys.stderr,
        )
    return 1 if runs["failed"] or unsaved else 0


# ---------------------------------------------------------------------- export
def _which(text: str):
    if text in ("best", "last"):
        return text
    if text in ("0", "1", "2"):
        return int(text)
    raise argparse.ArgumentTypeError(f"expected best, last, 0, 1 or 2, got {text!r}")


def add_export_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", metavar="RUN_DIR", help="a training run directory (from `train`)")
    p.add_argument("--out", required=True, type=_path, help="the .npz file to write")
    p.add_argument(
        "--which", type=_which, default="best", help="checkpoint: best (default), last, or rewind epoch 0, 1, 2"
    )
    p.add_argument("--onnx", metavar="PATH", help="also write an ONNX model (needs the onnx package)")


def run_export(args: argparse.Namespace) -> int:
    from .deploy import export_onnx, export_run, load_policy
    from .experiment.train import load_run_agent

    path = export_run(args.run_dir, args.out, args.which)
    meta = load_policy(path).meta
    print(
        f"wrote {path}: actor {meta['obs_dim']} -> {meta['hidden']} -> {meta['action_dim']} "
        f"(checkpoint {args.which}); load with trikaya_lite.deploy.load_policy"
    )
    if args.onnx:
        try:
            print(f"wrote {export_onnx(load_run_agent(args.run_dir, args.which), args.onnx)}")
        except ImportError as error:
            print(f"trikaya export: {error}", file=sys.stderr)
    return 0


# ---------------------------------------------------------------------- grade
def add_grade_arguments(p: argparse.ArgumentParser) -> None:
    from .course.grade import TIMEOUT_HELP

    p.add_argument("notebook", help="an exercise notebook, e.g. exercises/03_constraints.ipynb")
    p.add_argument(
        "--details",
        action="store_true",
        help="kept for compatibility: the table and the checkers' full messages are always printed",
    )
    p.add_argument("--output", metavar="FILE", help="also write the report (table and full messages) to FILE")
    p.add_argument("--timeout", type=_positive_float, metavar="SECONDS", help=TIMEOUT_HELP)


def run_grade(args: argparse.Namespace) -> int:
    from .course.__main__ import main as course_main

    return course_main(
        ["grade", args.notebook]
        + (["--details"] if args.details else [])
        + (["--output", args.output] if args.output else [])
        + (["--timeout", repr(args.timeout)] if args.timeout else [])
    )


COMMANDS: dict[str, tuple[str, Callable, Callable]] = {
    "train": ("train DDPG (or SAC, --algo sac) with ATACOM (Algorithm 4.1), resumable", add_train_arguments, run_train),
    "pipeline": (
        "Full -> pruning -> Ticket -> Random Short (Algorithms 4.1, 4.4, 4.5), resumable",
        add_pipeline_arguments,
        run_pipeline_command,
    ),
    "sweep": (
        "a grid of pipelines (tasks x seeds x sparsities x CSM) on a process pool, with statistics",
        add_sweep_arguments,
        run_sweep_command,
    ),
    "export": (
        "write a run's actor and observation normalisation as plain numpy arrays (.npz)",
        add_export_arguments,
        run_export,
    ),
    "grade": ("grade an exercise notebook (wraps pytest --nbval-lax)", add_grade_arguments, run_grade),
}


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrors(
        prog="trikaya", description="Trikaya course: DDPG on constraint manifolds and lottery-ticket networks."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineErrors)
    sub.required = True
    for name, (help_text, add_arguments, _) in COMMANDS.items():
        add_arguments(sub.add_parser(name, help=help_text, description=help_text))
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command][2](args)
    except ValueError as error:  # a bad value found past argparse (hidden sizes, a different run in --out)
        print(f"trikaya {args.command}: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a file system refusal no check foresaw: still one line naming the file
        print(f"trikaya {args.command}: error: {error.strerror or error}: {error.filename or ''}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"trikaya {args.command}: interrupted; rerun the same command to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
