"""The three branches of Chapter 5 as one resumable pipeline (Section 5.1.1).

For every seed, in ``out/seed_<s>/``:

1. ``full/``          Baseline-Full: dense DDPG trained by Algorithm 4.1.
2. ``pruning.json``   the survivors S_1, S_2 found by OSMP (Algorithm 3.2, structured) or IMP
                      (Algorithm 4.4, lines 9-24) on the best full agent.
3. ``ticket/``        the ticket: the late-rewind agent (epoch 1, Eq. 4.8) sliced to the survivors
                      (Eq. 4.11), trained by Algorithm 4.4, lines 25-38.
4. ``random_short/``  Baseline-Short: the same shape, a fresh random actor (Algorithm 4.5).

**Fair branches.** Algorithm 4.5 makes the actor's initialisation the one difference between the
ticket and Random Short. By default (``random_short_critic="ticket"``) Random Short therefore starts
from the very critic and critic target the ticket starts from (Full's late-rewind critic, sliced when
``prune_critic``); only its actor (and actor target) is fresh. ``random_short_critic="fresh"`` gives
Random Short a freshly initialised critic too, the arrangement before docs/learning.md's fixes, for an ablation: any
gap then mixes the actor's initialisation with the critic's head start.

With ``algo='sac'`` every branch is the SAC agent of Appendix A: the actor is pruned as DDPG's, and
with ``prune_critic`` both twin critics are pruned alike (each by its own row scores).

All branches share the seed, the hyper-parameters and the evaluation start states. Each stage is
resumable: the training runs resume from their last complete epoch, and a stage whose output
exists is skipped, so re-running the same command finishes an interrupted pipeline. IMP itself
restarts from the best full agent if it was interrupted (its result is written only at the end).

**Lockstep** (``run_pipeline(..., lockstep=True)``, ``pipeline --lockstep``; :func:`run_lockstep`):
the seeds go through each stage together, Full of all seeds in one
:func:`~trikaya_lite.experiment.lockstep.train_lockstep`, then the pruning (IMP's training rounds
in lockstep too), then the tickets and the Random Shorts of all seeds together (grouped by shape
when their sizes differ). The
folders, files and resume points are the plain pipeline's, and so are the numbers, to the proviso
of :mod:`~trikaya_lite.experiment.lockstep` (bit for bit where BLAS takes one kernel for stacked
and single products, ~1e-6 otherwise). Lockstep needs DDPG with ``update_backend`` 'auto' (the default),
'numpy' or 'compiled'.
"""

from __future__ import annotations

import functools
import itertools
import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import pruning
from ..agents import DDPG, DDPGConfig
from ..agents.sac import SAC, SACConfig
from ..tasks import TASKS
from ..tasks.base import ATACOM_RATES, atacom_substeps
from .analysis import BRANCH_LABELS
from .heldout import SCORE_FILE, score_run
from .protocol import load_protocol
from .train import ALGORITHMS, REWIND_EPOCHS, Trainer, RunSpec, config_for, load_run_agent, train

__all__ = [
    "PipelineSpec",
    "check_lockstep",
    "default_sparsity",
    "default_method",
    "progress_label",
    "run_lockstep",
    "run_pipeline",
    "RANDOM_SHORT_CRITICS",
]

RANDOM_SHORT_CRITICS = ("ticket", "fresh")  # Random Short's critic: the ticket's (default) or its own fresh one

# Table 5.1 (CSM on) and Table 5.4 (CSM off): full sizes and target sparsities
TABLE_5_1 = {"circular_track": 0.99, "planar_hit": 0.97, "planar_defend": 0.95, "iiwa_hit": 0.91}
TABLE_5_4_OFF = {"circular_track": ((200, 200), 0.90), "planar_hit": ((1024, 1024), 0.90)}


def default_sparsity(task: str, csm: bool = True) -> tuple[tuple[int, int], float]:
    """(full hidden sizes, zeta) of Table 5.1 with CSM, of Table 5.4 without (Section 5.7)."""
    if not csm:
        if task not in TABLE_5_4_OFF:
            raise ValueError(f"Table 5.4 gives CSM-off sizes only for {sorted(TABLE_5_4_OFF)}, not {task!r}")
        return TABLE_5_4_OFF[task]
    return (100, 100), TABLE_5_1.get(task, 0.99)


def default_method(task: str) -> str:
    """OSMP for the Circular Track, IMP elsewhere, as the thesis does (Section 3.4)."""
    return "osmp" if task == "circular_track" else "imp"


@dataclass
class PipelineSpec:
    """Everything that defines a pipeline run; the same spec in the same folder resumes it."""

    task: str = "circular_track"
    backend: str = "pymunk"
    csm: bool = True
    preset: str = "classroom"
    hidden: tuple[int, int] | None = None  # None: Table 5.1 / 5.4
    sparsity: float | None = None  # zeta; None: Table 5.1 / 5.4
    method: str | None = None  # 'osmp' | 'imp'; None: default_method(task)
    rounds: int = 3  # R (IMP)
    epochs_between: int = 1  # K (IMP)
    prune_critic: bool = False
    include_bias: bool = True  # fold the bias into the row score (Algorithm 4.4 line 17)
    rewind_epoch: int = 1  # late rewinding to epoch 1 (Eq. 4.8)
    seeds: tuple[int, ...] = (0,)
    eval_seed: int = 12345
    overrides: dict = field(default_factory=dict)  # DDPGConfig fields, e.g. {"actor_lr": 5e-4}
    algo: str = "ddpg"  # 'ddpg' | 'sac' (Appendix A; overrides are then SACConfig fields)
    random_short_critic: str = "ticket"  # 'ticket': the ticket's starting critic; 'fresh': its own
    atacom_rate: str = "control"  # 'physics': ATACOM at every physics substep (train's atacom_rate)
    heldout_score: bool = False  # each branch also scored by the protocol (experiment.heldout): <branch>/score.json

    def __post_init__(self):
        if self.random_short_critic not in RANDOM_SHORT_CRITICS:
            raise ValueError(
                f"random_short_critic must be one of {RANDOM_SHORT_CRITICS}, got {self.random_short_critic!r}"
            )
        if self.algo not in ALGORITHMS:
            raise ValueError(f"algo must be one of {sorted(ALGORITHMS)}, got {self.algo!r}")
        if self.atacom_rate not in ATACOM_RATES:
            raise ValueError(f"atacom_rate must be one of {ATACOM_RATES}, got {self.atacom_rate!r}")
        if self.atacom_rate != "control" and self.task in TASKS:  # a task without physics substeps: say so now
            atacom_substeps(TASKS[self.task](), self.atacom_rate)
        full_hidden, zeta = default_sparsity(self.task, self.csm)
        self.hidden = tuple(self.hidden) if self.hidden is not None else full_hidden
        self.sparsity = float(self.sparsity) if self.sparsity is not None else zeta
        pruning.per_round_fraction(self.sparsity, self.rounds)  # validates zeta and R
        self.method = self.method or default_method(self.task)
        if self.method not in ("osmp", "imp"):
            raise ValueError(f"method must be 'osmp' or 'imp', got {self.method!r}")
        if self.rewind_epoch not in REWIND_EPOCHS:
            raise ValueError(f"rewind_epoch must be one of the saved epochs {REWIND_EPOCHS}, got {self.rewind_epoch}")
        if not self.seeds:
            raise ValueError("seeds must name at least one seed")
        self.seeds = tuple(int(s) for s in self.seeds)
        self.full_config()  # validates preset and overrides

    def full_config(self) -> DDPGConfig | SACConfig:
        return config_for(self.algo, self.preset, hidden=self.hidden, **self.overrides)

    def small_config(self, actor_hidden, critic_hidden) -> DDPGConfig | SACConfig:
        return replace(self.full_config(), hidden=tuple(actor_hidden), critic_hidden=tuple(critic_hidden))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden"], d["seeds"] = list(self.hidden), list(self.seeds)
        if self.algo == "ddpg":  # a DDPG pipeline.json stays as it was before SAC existed
            del d["algo"]
        if self.atacom_rate == "control":  # and as it was before the physics rate existed
            del d["atacom_rate"]
        if not self.heldout_score:  # and before the protocol's held-out score existed
            del d["heldout_score"]
        return d


# ---------------------------------------------------------------------- stages
def progress_label(seed: int, branch: str | None = None, pruning_round: int | None = None) -> str:
    """What a progress bar of the pipeline trains: "seed 0: Full", "seed 0: pruning round 2", "seed 0: Ticket (LTH)"."""
    if (branch is None) == (pruning_round is None):
        raise ValueError(f"name either a branch or a pruning round, got branch={branch!r}, round={pruning_round!r}")
    if branch is not None and branch not in BRANCH_LABELS:
        raise ValueError(f"unknown branch {branch!r}; choose one of {list(BRANCH_LABELS)}")
    return f"seed {seed}: " + (BRANCH_LABELS[branch] if branch is not None else f"pruning round {pruning_round}")


def _train(spec: PipelineSpec, config: DDPGConfig | SACConfig, out: Path, seed: int, quiet: bool, initialize=None):
    """One branch's run (Algorithm 4.1); with ``heldout_score`` it keeps its last k actors and is then scored on the
    protocol's held-out states (:func:`~.heldout.score_run`), once: a resumed, finished run is only scored."""
    result = train(
        config,
        out,
        task=spec.task,
        backend=spec.backend,
        csm=spec.csm,
        seed=seed,
        eval_seed=spec.eval_seed,
        quiet=quiet,
        initialize=initialize,
        desc=progress_label(seed, branch=out.name),
        atacom_rate=spec.atacom_rate,
        keep_last_actors=_last_k(spec),
    )
    _score(spec, config, out, seed)
    return result


def _last_k(spec: PipelineSpec) -> int:
    """How many of a branch's last actors its run keeps: the protocol's k with ``heldout_score``, else none."""
    return load_protocol().last_k if spec.heldout_score else 0


def _score(spec: PipelineSpec, config: DDPGConfig | SACConfig, out: Path, seed: int) -> None:
    """With ``heldout_score``, score a trained branch on the protocol's held-out states (:func:`~.heldout.score_run`),
    once: a resumed branch that has its score.json is not scored again."""
    if spec.heldout_score and not (out / SCORE_FILE).exists():
        run = RunSpec(config, spec.task, spec.backend, spec.csm, seed, spec.eval_seed, spec.algo, spec.atacom_rate)
        score_run(out, run)


def find_survivors(spec: PipelineSpec, full_dir: Path, seed: int, quiet: bool) -> dict:
    """Prune the best full agent: OSMP in one step, or IMP with K epochs of training per round.

    With ``prune_critic``, SAC's two critics are pruned alike; ``critic2_survivors`` records Q_phi_2's.
    """
    agent = load_run_agent(full_dir, "best")
    if spec.method == "osmp":
        pruning.osmp(agent.actor, spec.sparsity, include_bias=spec.include_bias)
        if spec.prune_critic:
            for critic in getattr(agent, "critics", [agent.critic]):
                pruning.osmp(critic, spec.sparsity, include_bias=spec.include_bias)
        history, rounds = [pruning.alive_fraction(agent.actor)], 1
    else:
        trainer = Trainer(
            RunSpec(
                agent.config, spec.task, spec.backend, spec.csm, seed, spec.eval_seed, atacom_rate=spec.atacom_rate
            ),
            quiet=True,
        )
        trainer.agent = agent
        trainer.collect(agent.config.warmup, learn=False, desc=f"seed {seed}: IMP warm-up")  # no replay loaded
        epochs = itertools.count()

        def train_epoch():  # Algorithm 4.4, lines 9-24: K epochs of training before each pruning round
            label = progress_label(seed, pruning_round=next(epochs) // spec.epochs_between + 1)
            trainer.collect(agent.config.steps_per_epoch, learn=True, desc=label)

        result = pruning.imp(
            agent,
            spec.sparsity,
            spec.rounds,
            spec.epochs_between,
            train_epoch,
            prune_critic=spec.prune_critic,
            include_bias=spec.include_bias,
        )
        history, rounds = result.rho_history, result.rounds_run
    return _found(spec, agent, history, rounds)


def _found(spec: PipelineSpec, agent: DDPG | SAC, history: list, rounds: int) -> dict:
    """What ``pruning.json`` records of a pruned agent: its survivor sets, sizes and the rho history."""
    actor = pruning.survivors(agent.actor)
    critic = pruning.survivors(agent.critic) if spec.prune_critic else None
    found = {
        "method": spec.method,
        "sparsity": spec.sparsity,
        "rounds_run": rounds,
        "rho_history": history,
        "actor_survivors": actor,
        "critic_survivors": critic,
        "actor_hidden": [len(s) for s in actor],
        "critic_hidden": [len(s) for s in critic] if critic else list(agent.critic.hidden),
    }
    if getattr(agent, "critic2", None) is not None:  # SAC's, or DDPG's with twin_critics (TD3)
        found["critic2_survivors"] = pruning.survivors(agent.critic2) if spec.prune_critic else None
    return found


def install_ticket(agent: DDPG | SAC, rewind: DDPG | SAC, found: dict, actor: bool = True) -> None:
    """Overwrite a fresh agent of the ticket's shape with the sliced rewind networks (Alg. 4.4 lines 26-28).

    Actor, critic and both targets are sliced from the late-rewind agent with the same survivor
    sets (Eq. 4.11); the optimisers start fresh. A twin-critic DDPG (TD3) also gets Q_phi_2 and its target.
    SAC: the actor, both critics and their targets
    (each critic pair with its own survivors); its temperature starts afresh, as Random Short's.
    ``actor=False`` installs only the critics and keeps the agent's own fresh actor: Random Short
    starting from the ticket's critic (Algorithm 4.5 with the actor as the one difference).
    """

    def sliced(net, survivor_sets):
        return pruning.slice_ticket(net, survivor_sets) if survivor_sets else _copy(net)

    actor_sets, critic_sets = found["actor_survivors"], found["critic_survivors"]
    if isinstance(agent, SAC):
        critic2_sets = found.get("critic2_survivors")
        agent.set_networks(
            sliced(rewind.actor, actor_sets) if actor else agent.actor,
            sliced(rewind.critic, critic_sets),
            sliced(rewind.critic2, critic2_sets),
            sliced(rewind.critic_target, critic_sets),
            sliced(rewind.critic2_target, critic2_sets),
        )
        return
    pi, pi_target = (
        (sliced(rewind.actor, actor_sets), sliced(rewind.actor_target, actor_sets)) if actor else (agent.actor, None)
    )  # None: the fresh actor's own copy as its target
    twin = {}
    if agent.config.twin_critics:  # TD3's Q_phi_2, sliced with its own survivors as SAC's
        critic2_sets = found.get("critic2_survivors")
        twin = {
            "critic2": sliced(rewind.critic2, critic2_sets),
            "critic2_target": sliced(rewind.critic2_target, critic2_sets),
        }
    agent.set_networks(
        pi, sliced(rewind.critic, critic_sets), pi_target, sliced(rewind.critic_target, critic_sets), **twin
    )


def _copy(net):
    import copy

    return copy.deepcopy(net)


def _pruning_stage(spec: PipelineSpec, seed_dir: Path, seed: int, quiet: bool) -> dict:
    """``seed_dir/pruning.json``: read if it exists, else found on the best full agent and written."""
    pruning_file = seed_dir / "pruning.json"
    if pruning_file.exists():
        return json.loads(pruning_file.read_text())
    found = find_survivors(spec, seed_dir / "full", seed, quiet)
    _write_json(pruning_file, found)
    return found


def run_seed(spec: PipelineSpec, out: Path, seed: int, quiet: bool = False) -> None:
    """The three branches for one seed; completed stages are skipped, interrupted ones resumed."""
    seed_dir = out / f"seed_{seed}"
    full_dir = seed_dir / "full"
    _train(spec, spec.full_config(), full_dir, seed, quiet)
    found = _pruning_stage(spec, seed_dir, seed, quiet)
    small = spec.small_config(found["actor_hidden"], found["critic_hidden"])
    rewind = load_run_agent(full_dir, spec.rewind_epoch)
    _train(spec, small, seed_dir / "ticket", seed, quiet, initialize=lambda agent: install_ticket(agent, rewind, found))
    _train(
        spec,
        small,
        seed_dir / "random_short",
        seed,
        quiet,
        initialize=(lambda agent: install_ticket(agent, rewind, found, actor=False))
        if spec.random_short_critic == "ticket"
        else None,
    )


def check_lockstep(spec: PipelineSpec) -> None:
    """A ValueError naming the setting unless ``spec`` can run in lockstep: DDPG, ``update_backend`` not torch.

    Lockstep stacks K numpy-backend DDPG agents (:func:`~trikaya_lite.experiment.lockstep.lockstep_config`);
    a torch-backend run rounds differently, so lockstep could not reproduce the plain pipeline's numbers.
    """
    if spec.algo != "ddpg":
        raise ValueError(
            f"lockstep trains DDPG only (stacked numpy DDPG updates), got algo={spec.algo!r}; "
            f"run this pipeline without --lockstep"
        )
    from .lockstep import LOCKSTEP_BACKENDS, check_own_actor

    check_own_actor(spec.full_config())
    backend = spec.full_config().update_backend
    if backend not in LOCKSTEP_BACKENDS:
        raise ValueError(
            f"lockstep needs update_backend={' or '.join(map(repr, LOCKSTEP_BACKENDS))} (overrides {{'update_backend': "
            f"'numpy'}}, --update-backend numpy), got update_backend={backend!r}: the torch update "
            f"rounds differently, so lockstep could not reproduce it"
        )


def _train_together(
    spec: PipelineSpec, config: DDPGConfig, out: Path, seeds: list[int], branch: str, quiet: bool, initialize=None
) -> None:
    from .lockstep import train_lockstep

    train_lockstep(
        config,
        out,
        seeds,
        task=spec.task,
        backend=spec.backend,
        csm=spec.csm,
        eval_seed=spec.eval_seed,
        quiet=quiet,
        initialize=initialize,
        folder=f"seed_{{seed}}/{branch}",
        desc=f"seeds {', '.join(map(str, seeds))}: {BRANCH_LABELS[branch]}, in lockstep",
        atacom_rate=spec.atacom_rate,
        keep_last_actors=_last_k(spec),
    )
    for seed in seeds:  # the held-out score is evaluation only: one seed after another, as the plain runs
        _score(spec, config, out / f"seed_{seed}" / branch, seed)


def _imp_together(spec: PipelineSpec, agents: dict) -> dict[int, dict]:
    """:func:`find_survivors` by IMP (Algorithm 4.4, lines 9-24) for K seeds, their training epochs in lockstep.

    ``agents``: {seed: its best full agent}, all with one update count. Each seed runs
    :func:`pruning.imp` unchanged in a thread of its own (:func:`~.lockstep.run_jobs_in_lockstep`),
    whose ``train_epoch`` waits for the others: when all K have asked, one lockstep epoch trains the K agents (rebuilt from the agents each
    time, since a pruning round changes masks and resets the optimisers), then each thread prunes
    its own agent. The K seeds have one shape, so IMP's stop rule (on unit counts) ends them in the
    same round. Returns {seed: pruning.json's dict}.
    """
    from .lockstep import BatchedDDPG, Lockstep, run_jobs_in_lockstep

    seeds = list(agents)
    trainers = []
    for seed, agent in agents.items():
        trainer = Trainer(
            RunSpec(
                agent.config, spec.task, spec.backend, spec.csm, seed, spec.eval_seed, atacom_rate=spec.atacom_rate
            ),
            quiet=True,
        )
        trainer.agent = agent
        trainers.append(trainer)
    group = Lockstep(trainers)
    config = trainers[0].agent.config
    names = ", ".join(map(str, seeds))
    group.collect(config.warmup, learn=False, desc=f"seeds {names}: IMP warm-up")  # no replay loaded
    epochs = itertools.count()

    def train_epoch():  # one lockstep epoch, run when every seed's IMP asks for it
        group.batched = BatchedDDPG([t.agent for t in trainers])
        round_ = next(epochs) // spec.epochs_between + 1
        group.collect(config.steps_per_epoch, learn=True, desc=f"seeds {names}: pruning round {round_}")
        group.batched.write_back()

    def prune(agent, wait_for_epoch):
        result = pruning.imp(
            agent,
            spec.sparsity,
            spec.rounds,
            spec.epochs_between,
            wait_for_epoch,
            prune_critic=spec.prune_critic,
            include_bias=spec.include_bias,
        )
        return _found(spec, agent, result.rho_history, result.rounds_run)

    return run_jobs_in_lockstep({seed: functools.partial(prune, agent) for seed, agent in agents.items()}, train_epoch)


def run_lockstep(spec: PipelineSpec, out: Path, seeds, quiet: bool = False) -> None:
    """:func:`run_seed` for ``seeds`` stage by stage, each branch's seeds trained together (lockstep).

    Full of all seeds in one lockstep run; then the pruning; then the tickets (Algorithm 4.4,
    lines 25-38) and the Random Shorts (Algorithm 4.5) of all seeds in lockstep, one group per ticket
    shape (seeds whose survivor counts differ cannot be stacked). Folders, files and resume are
    :func:`run_seed`'s, so an interrupted run resumes under either function.

    Pruning: OSMP (Algorithm 3.2) is one shot, with nothing to train, so it runs per seed. IMP's
    training rounds run in lockstep (:func:`_imp_together`) for the seeds whose best-J agents have
    one update count (their best epoch): the stacked update takes one Adam step count for all K, so
    seeds whose best epochs differ form separate groups.
    """
    from .lockstep import check_seeds

    check_lockstep(spec)
    seeds = check_seeds(seeds)
    _train_together(spec, spec.full_config(), out, seeds, "full", quiet)
    todo = [seed for seed in seeds if not (out / f"seed_{seed}" / "pruning.json").exists()]
    if spec.method == "imp" and todo:
        best = {seed: load_run_agent(out / f"seed_{seed}" / "full", "best") for seed in todo}
        by_updates: dict[int, list[int]] = {}
        for seed in todo:
            by_updates.setdefault(best[seed].updates, []).append(seed)
        for group in by_updates.values():
            results = _imp_together(spec, {seed: best[seed] for seed in group})
            for seed in group:
                _write_json(out / f"seed_{seed}" / "pruning.json", results[seed])
    found = {seed: _pruning_stage(spec, out / f"seed_{seed}", seed, quiet) for seed in seeds}
    shapes: dict[tuple, list[int]] = {}
    for seed in seeds:
        shapes.setdefault((tuple(found[seed]["actor_hidden"]), tuple(found[seed]["critic_hidden"])), []).append(seed)
    for (actor_hidden, critic_hidden), group in shapes.items():
        small = spec.small_config(actor_hidden, critic_hidden)
        rewind = {seed: load_run_agent(out / f"seed_{seed}" / "full", spec.rewind_epoch) for seed in group}
        _train_together(
            spec,
            small,
            out,
            group,
            "ticket",
            quiet,
            initialize=lambda seed, agent: install_ticket(agent, rewind[seed], found[seed]),
        )
        _train_together(
            spec,
            small,
            out,
            group,
            "random_short",
            quiet,
            initialize=(lambda seed, agent: install_ticket(agent, rewind[seed], found[seed], actor=False))
            if spec.random_short_critic == "ticket"
            else None,
        )


def run_pipeline(spec: PipelineSpec, out: str | Path, quiet: bool = False, lockstep: bool = False) -> dict:
    """Full -> pruning -> Ticket -> Random Short for every seed, then the summary and figures.

    ``lockstep``: each stage for all seeds together (:func:`run_lockstep`), the same folders and numbers.
    """
    if lockstep:
        check_lockstep(spec)  # before anything is written
    from .folders import check_kind, checked_dir, locked
    from .report import write_report

    out = checked_dir(out)
    with locked(out, "pipeline folder"):  # one writer per pipeline folder (and none while a sweep holds it)
        check_kind(out, "pipeline")  # not into a training run or a sweep folder
        spec_file = out / "pipeline.json"
        if spec_file.exists() and json.loads(spec_file.read_text()) != spec.to_dict():
            raise ValueError(f"{out} holds a different pipeline; use another --out or remove it")
        _write_json(spec_file, spec.to_dict())
        if lockstep:
            run_lockstep(spec, out, spec.seeds, quiet)
        else:
            for seed in spec.seeds:
                run_seed(spec, out, seed, quiet)
        return write_report(out, spec)


def _write_json(path: Path, data) -> None:
    from .folders import write_atomic

    write_atomic(path, json.dumps(data, indent=1, default=_jsonable))  # whole or not at all; a failure names path


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} as JSON")
