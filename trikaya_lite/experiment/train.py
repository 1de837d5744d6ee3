"""The training loop: Algorithm 4.1 (epochs, evaluation, checkpoints) around Algorithm 4.3 (LEARN).

    warm-up      fill the replay buffer with ``warmup`` transitions, no updates
    epoch 0      evaluate the untrained agent; checkpoint epoch 0            (Alg. 4.1, lines 5-7)
    epoch i>=1   LEARN: ``steps_per_epoch`` env steps, one update per step  (Alg. 4.1 line 10, Alg. 4.3)
                 evaluate the deterministic policy on ``episodes_per_test`` episodes
                 checkpoint epochs 1, 2 (late rewinding) and the best J        (Alg. 4.1, lines 11-16)

Each epoch's LEARN starts a fresh training episode (as MushroomRL's ``Core.learn`` does), so
the only state carried between epochs is the agent, its replay buffer, the optimiser states
and the random generators. They are all saved with every epoch in ``last_epoch_NNNN``; a run
killed at any moment and restarted with the same arguments continues from the last complete
epoch and writes the same log as an uninterrupted run (apart from the machine columns).
If the newest resume state is unreadable (truncated, edited), the run resumes from the newest
readable one and says so on stderr; with none readable it refuses, naming the files, rather than
start again over a log that holds finished epochs. One process at a time may write to ``out``
(:func:`~trikaya_lite.experiment.folders.locked`). A run knows what it is: the resume state records the
run's spec, and a command that asks for another run (another seed, learning rate, task) is refused,
whether or not ``run.json`` is still there; ``run.json`` is written atomically after that check.
A folder holding a pipeline or a sweep is refused as ``out``.

``algo='sac'`` runs the same loop with the SAC agent of Appendix A (:mod:`trikaya_lite.agents.sac`):
its log adds the entropy metric E and the temperature alpha, and its run.json names ``algo``
(a run.json without it is a DDPG run).

Files in ``out``::

    run.json                       what was asked for (task, backend, seed, config)
    log.csv, log.jsonl             one row per epoch (:mod:`.logs`)
    checkpoints/epoch_000 ... 002  agents for late rewinding
    checkpoints/best               the agent with the best J so far
    checkpoints/last_epoch_NNNN    agent + replay + RNG states + history: resume point
    actors/epoch_NNNN.pt           with ``keep_last_actors=K``: the actor state_dicts of the last K epochs
"""

from __future__ import annotations

import copy
import json
import shutil
import sys
import time
from collections import deque
from contextlib import ExitStack, contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from .. import make
from ..agents import DDPG, DDPGConfig
from ..agents.sac import SAC, SACConfig
from ..fast import VectorManifoldEnv, accelerate, supports_vector
from ..metrics import compute_metrics
from ..tasks import TASKS
from .checkpoints import load_agent_with_metadata, load_checkpoint, save_agent, save_checkpoint
from .evaluate import evaluate, rollout_vector
from .folders import check_kind, checked_dir, locked, read_regular, write_atomic
from .logs import COLUMNS, SAC_COLUMNS, EpochLog, ResourceMeter
from .presets import PRESETS, preset_config

__all__ = [
    "RunSpec",
    "TrainResult",
    "Trainer",
    "train",
    "latest_state",
    "resume_point",
    "load_run_agent",
    "read_run_spec",
    "diverged",
    "REWIND_EPOCHS",
    "ALGORITHMS",
    "config_for",
    "kept_actors",
    "weight_averaged_actor",
    "average_actor_states",
]

REWIND_EPOCHS = (0, 1, 2)
RUN_JSON_LIMIT = 16 * 1024 * 1024
# algo -> (agent class, config class, log columns)
ALGORITHMS = {"ddpg": (DDPG, DDPGConfig, COLUMNS), "sac": (SAC, SACConfig, SAC_COLUMNS)}


def _check_algo(algo: str) -> str:
    if algo not in ALGORITHMS:
        raise ValueError(f"algo must be one of {sorted(ALGORITHMS)}, got {algo!r}")
    return algo


def config_for(algo: str, preset: str, **overrides) -> DDPGConfig | SACConfig:
    """The config of ``algo`` for preset ``name`` with ``overrides`` (None values ignored).

    SAC shares the preset's budget and Table 5.2 entries, not its DDPG-only ones (noise, pre-tanh penalty).
    """
    if _check_algo(algo) == "ddpg":
        return preset_config(preset, **overrides)
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; choose one of {sorted(PRESETS)}")
    return SACConfig.from_preset(PRESETS[preset], **overrides)


def diverged(epoch: int, seed: int | None = None) -> ValueError:
    """The error of a run whose networks became non-finite during ``epoch`` (e.g. a learning rate of 1e9)."""
    which = "" if seed is None else f" (seed {seed})"
    return ValueError(f"training diverged at epoch {epoch}{which} (non-finite parameters); lower the learning rate")


def fit(learner, t: int, steps_per_fit: int) -> None:
    """Algorithm 4.3, line 19: after every ``steps_per_fit`` env steps (``t`` counts them), as many
    updates of the actor-critic from D, once D holds the warm-up. ``learner`` is an agent or the
    lockstep's :class:`~trikaya_lite.experiment.lockstep.BatchedDDPG` (``ready()``, ``update()``)."""
    if t % steps_per_fit == 0 and learner.ready():
        for _ in range(steps_per_fit):
            learner.update()


def learn_phase(runner, epoch: int, config) -> None:
    """The training half of an epoch (Algorithm 4.1): epoch 0 collects the warm-up without updates,
    epoch i runs LEARN (Algorithm 4.3), ``steps_per_epoch`` steps each followed by its update.

    ``runner`` is a :class:`Trainer` or a :class:`~trikaya_lite.experiment.lockstep.Lockstep`
    (anything with ``collect(steps, learn, desc)``).
    """
    if epoch == 0:
        if config.warmup:
            runner.collect(config.warmup, learn=False, desc="warm-up")
    else:
        runner.collect(config.steps_per_epoch, learn=True, desc=f"epoch {epoch}")


def epoch_row(
    epoch: int, metrics, trainer: "Trainer", machine: dict, times: tuple[float, float, float], extra: dict | None = None
) -> dict:
    """One row of ``log.csv``/``log.jsonl``: the evaluation's metrics (Algorithm 4.2), the counters and losses
    of ``trainer``'s agent, the machine columns and the seconds spent training (t0..t1) and evaluating (t1..t2)."""
    t0, t1, t2 = times
    losses = {k: float(v) for k, v in trainer.agent.last_losses.items()}
    return {
        "epoch": epoch,
        **metrics.summary(),
        **(extra or {}),
        "env_steps": trainer.env_steps,
        "updates": trainer.agent.updates,
        "critic_loss": losses.get("critic"),
        "actor_loss": losses.get("actor"),
        **machine,
        "train_time_s": t1 - t0,
        "eval_time_s": t2 - t1,
        "outcomes": metrics.outcomes,
    }


def _algo_of(config) -> str:
    return "sac" if isinstance(config, SACConfig) else "ddpg"


@dataclass
class RunSpec:
    """What a run is: the same spec in the same ``out`` resumes, a different one is refused."""

    config: DDPGConfig | SACConfig = field(default_factory=DDPGConfig)
    task: str = "circular_track"
    backend: str = "pymunk"
    csm: bool = True
    seed: int = 0
    eval_seed: int = 12345
    algo: str | None = None  # 'ddpg' | 'sac'; None: the config's
    atacom_rate: str = "control"  # 'physics': ATACOM re-projects at every physics substep (tasks.base.atacom_substeps)

    def __post_init__(self):
        from ..tasks.base import ATACOM_RATES, check_flag

        check_flag("csm", self.csm)
        if self.atacom_rate not in ATACOM_RATES:
            raise ValueError(f"atacom_rate must be one of {ATACOM_RATES}, got {self.atacom_rate!r}")
        self.algo = _algo_of(self.config) if self.algo is None else _check_algo(self.algo)
        if not isinstance(self.config, ALGORITHMS[self.algo][1]):
            raise ValueError(
                f"algo {self.algo!r} needs a {ALGORITHMS[self.algo][1].__name__}, got a {type(self.config).__name__}"
            )

    def to_dict(self) -> dict:
        d = asdict(self)
        d["config"] = self.config.to_dict()
        if self.algo == "ddpg":  # DDPG's run.json stays as it was before SAC existed
            del d["algo"]
        if self.atacom_rate == "control":  # and as it was before the physics rate existed
            del d["atacom_rate"]
        return d

    def make_env(self):
        """The env this run trains and evaluates on: ``make(task, backend, csm, atacom_rate)``."""
        return make(self.task, backend=self.backend, csm=self.csm, atacom_rate=self.atacom_rate)

    @classmethod
    def from_dict(cls, d: dict) -> "RunSpec":
        algo = _check_algo(d.get("algo", "ddpg"))
        return cls(**{**d, "algo": algo, "config": ALGORITHMS[algo][1].from_dict(d["config"])})


@dataclass
class TrainResult:
    agent: DDPG | SAC
    history: list[dict]
    best: dict
    out: Path | None

    @property
    def final(self) -> dict:
        return self.history[-1]


def vector_eval_env(spec: RunSpec, copies: int = 1) -> VectorManifoldEnv | None:
    """``copies`` x ``episodes_per_test`` copies of the evaluation env side by side, or None.

    None when the task has no vectorised version, or for a single copy (a plain env is faster there).
    """
    task = TASKS[spec.task]()
    if copies * spec.config.episodes_per_test < 2 or not supports_vector(task, spec.backend):
        return None
    return VectorManifoldEnv(
        task, copies * spec.config.episodes_per_test, backend=spec.backend, csm=spec.csm, atacom_rate=spec.atacom_rate
    )


class Trainer:
    """The pieces of one run and the steps of Algorithm 4.1; :func:`train` strings them together."""

    def __init__(self, spec: RunSpec, out: str | Path | None = None, quiet: bool = False):
        self.spec, self.quiet = spec, quiet
        self.out = Path(out) if out is not None else None
        self.env = spec.make_env()
        self.eval_env = spec.make_env()
        self.eval_vector = vector_eval_env(spec)
        agent_class, _, columns = ALGORITHMS[spec.algo]
        # the config's update_backend: the numpy or compiled update attached (trikaya_lite.fast), or torch's
        self.agent = accelerate(agent_class.for_env(self.env, spec.config, seed=spec.seed))
        env_seed, warmup_seed = np.random.SeedSequence([spec.seed, 1]).spawn(2)
        self.env.reset(seed=int(env_seed.generate_state(1)[0]))
        self.warmup_rng = np.random.default_rng(warmup_seed)
        self.history: list[dict] = []
        self.best: dict | None = None
        self.env_steps = 0
        self.log = EpochLog(self.out, columns) if self.out is not None else None
        self.meter = ResourceMeter()
        self.epoch = 0  # the epoch being run, for error messages
        self.keep_last_actors = 0  # > 0: keep the actors of the last K epochs in out/actors (:meth:`keep_actor`)
        # policy_average_epochs W > 1: the actors at the ends of the last W epochs, and their weight mean
        self.recent_actors: deque = deque(maxlen=spec.config.policy_average_epochs)
        self.averaged_actor: dict | None = None

    # ------------------------------------------------------------------ Algorithm 4.3
    def collect(self, steps: int, learn: bool, desc: str) -> None:
        """LEARN (Algorithm 4.3, lines 6-19): run ``steps`` env steps from a fresh episode.

        Actions: the noisy policy (line 9), or uniform random ones in a uniform warm-up. ATACOM
        (lines 10-17) happens inside ``env.step``. Each transition goes to the replay buffer
        (line 19); with ``learn``, every ``steps_per_fit`` steps are followed by as many updates.
        """
        cfg, agent, env = self.spec.config, self.agent, self.env
        uniform = not learn and cfg.warmup_actions == "uniform"
        low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
        obs, _ = env.reset()
        agent.noise.reset()
        bar = _progress(steps, desc, self.quiet, leave=False)
        for t in range(1, steps + 1):
            action = self.warmup_rng.uniform(low, high) if uniform else agent.explore(obs)
            try:
                next_obs, reward, terminated, truncated, _ = env.step(action)
            except ValueError:  # the env refuses a non-finite action: the actor diverged, so say that
                if not np.isfinite(action).all():
                    raise diverged(self.epoch) from None
                raise
            agent.store(obs, action, reward, next_obs, terminated)
            obs = next_obs
            if terminated or truncated:
                obs, _ = env.reset()
                agent.noise.reset()
            if learn:
                fit(agent, t, cfg.steps_per_fit)
            if t % 250 == 0 or t == steps:
                bar.update(t - bar.n)
        bar.close()
        self.env_steps += steps

    # ------------------------------------------------------------------ Algorithm 4.1
    def evaluate(self, visited: list | None = None):
        """J, R, C_avg, C_max, C_dq_max of the deterministic policy (Algorithm 4.1 lines 5 and 11, Alg. 4.2).

        With a list ``visited``, every observation the policy is asked about is appended to it.
        """
        frozen = self.agent.frozen_policy()
        if self.eval_vector is not None:  # the episodes side by side: the same numbers, far fewer Python calls
            records = rollout_vector(self.eval_vector, frozen, seed=self.spec.eval_seed, visited=visited)
            return compute_metrics(records, self.eval_env.task.gamma)

        def recording(obs):
            visited.append(obs)
            return frozen(obs)

        policy = frozen if visited is None else recording
        return evaluate(self.eval_env, policy, self.spec.config.episodes_per_test, seed=self.spec.eval_seed)

    def entropy_metrics(self, visited: list) -> dict:
        """SAC: the entropy metric E over the evaluation's states (Section 5.1.3) and the temperature alpha.

        E's action samples come from a generator seeded by ``eval_seed`` alone, so E changes from
        epoch to epoch only through the policy, and training's random streams are untouched.
        """
        rng = np.random.default_rng(self.spec.eval_seed)
        return {"E": self.agent.entropy(np.array(visited), rng), "alpha": self.agent.alpha}

    def run_epoch(self, epoch: int) -> dict:
        """Epoch 0: warm-up and the untrained agent's metrics; epoch i: LEARN, then metrics."""
        cfg = self.spec.config
        self.epoch = epoch
        self.meter.start()
        t0 = time.perf_counter()
        learn_phase(self, epoch, cfg)
        if epoch > 0 and not self.agent.parameters_finite():
            raise diverged(epoch)
        self.remember_actor()
        t1 = time.perf_counter()
        visited = [] if self.spec.algo == "sac" else None
        with self.evaluated_policy():
            metrics = self.evaluate(visited)
            extra = self.entropy_metrics(visited) if visited is not None else {}
        t2 = time.perf_counter()
        return epoch_row(epoch, metrics, self, self.meter.stop(), (t0, t1, t2), extra)

    def end_epoch(self, row: dict) -> None:
        """Record the row; save rewind, best-J and resume checkpoints (Algorithm 4.1, lines 7 and 12-16)."""
        epoch = row["epoch"]
        self.history.append(row)
        improved = self.best is None or row["J"] > self.best["J"]
        if improved:
            self.best = row
        if self.out is None:
            return
        ckpt = self.out / "checkpoints"
        meta = {"epoch": epoch, "metrics": row, "run": self.spec.to_dict()}
        if epoch in REWIND_EPOCHS:  # late rewinding goes back to the trained weights, never to an average
            save_agent(ckpt / f"epoch_{epoch:03d}", self.agent, **meta)
        if improved:
            with self.evaluated_policy() as agent:  # the best agent is the policy the row's J was measured on
                save_agent(ckpt / "best", agent, **meta)
        self.save_state(epoch)
        self.log.append(row)
        if self.keep_last_actors:
            with self.evaluated_policy():
                self.keep_actor(epoch)

    def remember_actor(self) -> None:
        """With ``policy_average_epochs`` W > 1: add the epoch's actor to the last W epochs' and form their weight mean,
        the policy the epoch evaluates (:meth:`evaluated_policy`). Not in the thesis (docs/learning_hockey.md section 15)."""
        if self.spec.config.policy_average_epochs == 1:
            return
        self.recent_actors.append({key: value.clone() for key, value in self.agent.actor.state_dict().items()})
        self.averaged_actor = average_actor_states(list(self.recent_actors))

    @contextmanager
    def evaluated_policy(self):
        """The agent with the actor Algorithm 4.1 evaluates, saves as best and keeps: the epoch's own (W = 1, the
        thesis) or, with ``policy_average_epochs`` W > 1, the weight mean of the last W epochs' actors, swapped in for
        the duration. The swap copies in place (the fast update's views of the weights see it) and puts the trained
        weights back bit for bit, so learning never sees the average."""
        if self.averaged_actor is None:
            yield self.agent
            return
        actor = self.agent.actor
        trained = {key: value.clone() for key, value in actor.state_dict().items()}
        actor.load_state_dict(self.averaged_actor)
        try:
            yield self.agent
        finally:
            actor.load_state_dict(trained)

    def keep_actor(self, epoch: int) -> None:
        """Write the actor's state_dict to ``actors/epoch_NNNN.pt``; keep only the newest ``keep_last_actors``."""
        folder = self.out / "actors"
        folder.mkdir(exist_ok=True)
        torch.save(self.agent.actor.state_dict(), folder / f"epoch_{epoch:04d}.pt")
        for old in sorted(folder.glob("epoch_*.pt"))[: -self.keep_last_actors]:
            old.unlink()

    # ------------------------------------------------------------------ resume
    def save_state(self, epoch: int) -> None:
        """Everything needed to continue after ``epoch``: written and read back first, older states removed after.

        Until the new state has been verified, the older one stays the resume point.
        """
        ckpt = self.out / "checkpoints"
        tensors = {
            "agent": self.agent.state_dict(),
            "replay": self.agent.replay.state_dict(),
            "torch_rng": torch.get_rng_state(),
        }
        if self.spec.config.policy_average_epochs > 1:  # the window the next epochs' averages continue
            tensors["recent_actors"] = list(self.recent_actors)
        meta = {
            "kind": "resume",
            "epoch": epoch,
            "run": self.spec.to_dict(),
            "agent": self.agent.spec(),
            "history": self.history,
            "best": self.best,
            "env_steps": self.env_steps,
            "rng": {
                "agent": self.agent.rng_state(),
                "env": self.env.np_random.bit_generator.state,
                "warmup": self.warmup_rng.bit_generator.state,
            },
        }
        save_checkpoint(ckpt / f"last_epoch_{epoch:04d}", tensors, meta)
        load_checkpoint(ckpt / f"last_epoch_{epoch:04d}")  # raises (older states kept) if it does not read back
        self.remove_older_states(epoch)

    def remove_older_states(self, epoch: int) -> None:
        """Delete every resume state but ``last_epoch_<epoch>`` (which has been verified)."""
        ckpt = self.out / "checkpoints"
        for old in ckpt.glob("last_epoch_*.json"):
            if old.stem != f"last_epoch_{epoch:04d}":
                old.unlink()
                old.with_suffix(".pt").unlink(missing_ok=True)

    def restore(self, stem: Path) -> int:
        """Load a ``last_epoch_NNNN`` state; returns its epoch. The log files are rewritten to match.

        The state must be one of this run's: the spec it records is checked against ``self.spec``.
        """
        tensors, meta = load_checkpoint(stem)
        _check_state_spec(stem, meta, self.spec)
        self.agent.load_state_dict(tensors["agent"])
        self.agent.replay.load_state_dict(tensors["replay"])
        torch.set_rng_state(tensors["torch_rng"])
        if self.spec.config.policy_average_epochs > 1:
            self.recent_actors.extend(tensors["recent_actors"])
            self.averaged_actor = average_actor_states(list(self.recent_actors))
        rng = meta["rng"]
        self.agent.set_rng_state(rng["agent"])
        self.env.np_random.bit_generator.state = rng["env"]
        self.warmup_rng.bit_generator.state = rng["warmup"]
        self.history, self.best, self.env_steps = meta["history"], meta["best"], meta["env_steps"]
        if self.log is not None:
            self.log.rewrite(self.history)
        return int(meta["epoch"])

    def start(self, overwrite: bool = False, resume: bool = True) -> int:
        """Prepare ``out`` (which the caller has locked) and restore its resume point: the next epoch to run.

        A log that holds epochs with no resume state to continue them is refused: appending
        epoch 0 after them would corrupt it (``0 1 2 0 1 2``).
        """
        if self.out is None:
            return 0
        check_kind(self.out, "run", "out")
        missing_spec = _prepare_out(self.out, self.spec, overwrite)
        state = resume_point(self.out)
        if state is None:
            logged = self.log.jsonl_path.exists() and self.log.jsonl_path.read_text().strip()
            if logged:
                raise ValueError(
                    f"{self.log.jsonl_path} already holds epochs but {self.out / 'checkpoints'} has no "
                    f"resume state to continue them; pass overwrite=True (--overwrite) to start afresh"
                )
            start = 0
        elif not resume:
            raise ValueError(f"{self.out} already holds a run; pass resume=True or overwrite=True")
        else:
            start = self.restore(state) + 1  # refuses a state of another run
        if missing_spec:
            write_atomic(self.out / "run.json", json.dumps(self.spec.to_dict(), indent=1, sort_keys=True))
        return start


def _states(out: str | Path):
    """(stem, None) for each readable ``last_epoch_NNNN`` of ``out``, newest first, or (stem, error message)."""
    for js in sorted((Path(out) / "checkpoints").glob("last_epoch_*.json"), reverse=True):
        stem = js.with_suffix("")
        try:
            load_checkpoint(stem)
        except ValueError as error:
            yield stem, str(error)
            continue
        yield stem, None


def latest_state(out: str | Path) -> Path | None:
    """The newest readable ``last_epoch_NNNN`` checkpoint in ``out`` (sha256 verified), or None."""
    return next((stem for stem, error in _states(out) if error is None), None)


def resume_point(out: str | Path) -> Path | None:
    """Where a run in ``out`` resumes: its newest readable resume state, or None if it has none at all.

    Newer unreadable states are skipped with a message on stderr; if there are resume states
    but none is readable, a ValueError names them (restarting would throw the finished epochs away).
    """
    problems = []
    for stem, error in _states(out):
        if error is None:
            if problems:
                print(
                    f"trikaya: resuming {out} from {stem.name}, the newest readable resume state; skipped "
                    f"{'; '.join(problems)}",
                    file=sys.stderr,
                )
            return stem
        problems.append(error)
    if problems:
        raise ValueError(
            f"cannot resume {out}: no readable resume state ({'; '.join(problems)}); move the "
            f"checkpoints away or pass overwrite=True (--overwrite) to start afresh"
        )
    return None


def read_run_spec(out: str | Path) -> dict:
    """The parsed ``<out>/run.json``; an unreadable one is a ValueError naming the file."""
    run_file = Path(out) / "run.json"
    try:
        saved = json.loads(read_regular(run_file, RUN_JSON_LIMIT, "run spec"))
    except FileNotFoundError:
        raise ValueError(f"{out} is not a training run: it has no run.json") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{run_file} is corrupt: {error}") from None
    if not isinstance(saved, dict):
        raise ValueError(f"{run_file} is corrupt: expected a JSON object, got {type(saved).__name__}")
    return saved


def _prepare_out(out: Path, spec: RunSpec, overwrite: bool) -> bool:
    """Create ``out`` or check that its ``run.json`` holds the same run; ``overwrite`` starts it afresh.

    True if ``run.json`` is missing: the caller writes it once the resume state (if any) is known to be this run's.
    """
    run_file = out / "run.json"
    if overwrite and out.exists():
        for name in ("checkpoints", "log.csv", "log.jsonl", "run.json"):
            target = out / name
            shutil.rmtree(target) if target.is_dir() else target.unlink(missing_ok=True)
    if run_file.exists():
        saved = read_run_spec(out)
        try:  # a run.json from before a config field existed compares with that field's default
            saved = RunSpec.from_dict(saved).to_dict()
        except (TypeError, ValueError, KeyError):
            pass
        if saved != spec.to_dict():
            raise ValueError(
                f"{out} holds a different run ({_differences(saved, spec.to_dict())}); "
                f"use another out directory or overwrite=True (--overwrite)"
            )
        return False
    out.mkdir(parents=True, exist_ok=True)
    return True


def _check_state_spec(stem: Path, meta: dict, spec: RunSpec) -> None:
    """A ValueError naming the state file unless the resume state ``stem`` was written by the run ``spec``."""
    saved = meta.get("run")
    try:  # a state from before a config field existed compares with that field's default
        saved = RunSpec.from_dict(saved).to_dict()
    except (TypeError, ValueError, KeyError, AttributeError):
        pass
    wanted = spec.to_dict()
    if saved != wanted:
        what = _differences(saved, wanted) if isinstance(saved, dict) else f"no run spec: {saved!r}"
        raise ValueError(
            f"{stem.parent.parent} holds a different run: its resume state {stem.name}.json records "
            f"{what}; use another out directory or overwrite=True (--overwrite)"
        )


def _differences(saved: dict, wanted: dict, prefix: str = "") -> str:
    diffs = []
    for key in sorted(set(saved) | set(wanted)):
        a, b = saved.get(key), wanted.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            inner = _differences(a, b, f"{prefix}{key}.")
            if inner:
                diffs.append(inner)
        elif a != b:
            diffs.append(f"{prefix}{key}: {a!r} there, {b!r} now")
    return "; ".join(diffs)


def _progress(total: int, desc: str, quiet: bool, leave: bool = True, initial: int = 0):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, disable=quiet, leave=leave, initial=initial, dynamic_ncols=True)


def train(
    config: DDPGConfig | SACConfig | str | None = None,
    out: str | Path | None = None,
    *,
    task: str = "circular_track",
    backend: str = "pymunk",
    csm: bool = True,
    seed: int = 0,
    eval_seed: int = 12345,
    quiet: bool | None = None,
    overwrite: bool = False,
    resume: bool = True,
    initialize: Callable[[DDPG | SAC], None] | None = None,
    algo: str | None = None,
    desc: str = "epochs",
    keep_last_actors: int = 0,
    atacom_rate: str = "control",
) -> TrainResult:
    """Train DDPG (or SAC, Appendix A) with ATACOM: Algorithm 4.1 (with Algorithm 4.3 as LEARN), resumable.

    ``config`` is a :class:`DDPGConfig` / :class:`SACConfig` or a preset name ('thesis',
    'classroom', 'test'); None picks 'test' under the test suite and 'classroom' otherwise.
    ``algo`` ('ddpg' or 'sac') defaults to the config's kind, 'ddpg' for a preset name. With ``out`` every epoch
    is logged and checkpointed there, and a run found there is resumed (``resume=False``
    refuses to). ``quiet`` (default: under the test suite) hides the progress bars.
    ``initialize(agent)`` may change the fresh agent before epoch 0 (e.g. install a sliced
    ticket); it runs on resume too, before the checkpoint's state is loaded over it.
    ``keep_last_actors=K`` (with ``out``) also keeps the actor state_dicts of the last K epochs in
    ``out/actors`` (:func:`kept_actors` reads them back), e.g. to score a run by its last epochs' agents.
    ``atacom_rate="physics"`` (hockey tasks) trains and evaluates with ATACOM re-projected at every physics substep
    (a deviation from the thesis, docs/learning_hockey.md section 8). Returns the agent of the last epoch, the per-epoch history and the best-J row.
    """
    from ..run_mode import running_as_test
    from .presets import default_preset

    if config is None or isinstance(config, str):
        config = config_for(_check_algo(algo or "ddpg"), config or default_preset())
    if not isinstance(config, (DDPGConfig, SACConfig)):
        raise ValueError(f"config must be a DDPGConfig, a SACConfig or a preset name, got {type(config).__name__}")
    quiet = running_as_test() if quiet is None else quiet
    spec = RunSpec(config, task, backend, csm, int(seed), int(eval_seed), algo, atacom_rate)
    with ExitStack() as stack:
        if out is not None:
            out = checked_dir(out, "out")
            stack.enter_context(locked(out, "run folder"))  # one writer per run, until training ends
        trainer = Trainer(spec, out, quiet)
        trainer.keep_last_actors = check_keep_last_actors(keep_last_actors, out)
        if initialize is not None:
            initialize(trainer.agent)
        start = trainer.start(overwrite, resume)
        bar = _progress(config.epochs + 1, desc, quiet, initial=start)  # desc: what the bar trains
        for epoch in range(start, config.epochs + 1):
            row = trainer.run_epoch(epoch)
            trainer.end_epoch(row)
            bar.set_postfix(J=f"{row['J']:.2f}", R=f"{row['R']:.0f}", C_max=f"{row['C_max']:.1e}")
            bar.update(1)
        bar.close()
    return TrainResult(trainer.agent, trainer.history, trainer.best, out)


def check_keep_last_actors(keep_last_actors, out) -> int:
    """``keep_last_actors`` if it is an integer >= 0 that has a run folder to keep the actors in, else a ValueError
    naming it (:func:`train` and :func:`~.lockstep.train_lockstep` take it alike)."""
    if isinstance(keep_last_actors, bool) or not isinstance(keep_last_actors, int) or keep_last_actors < 0:
        raise ValueError(f"keep_last_actors must be an integer >= 0, got {keep_last_actors!r}")
    if keep_last_actors and out is None:
        raise ValueError("keep_last_actors needs a run folder: pass out")
    return keep_last_actors


def kept_actors(out: str | Path) -> dict[int, DDPG | SAC]:
    """epoch -> the run's agent with the actor kept at that epoch (``train(..., keep_last_actors=K)``).

    Each agent is the run's final agent (same config, normalisation and critic) with that epoch's
    actor loaded, so its ``frozen_policy()`` is the epoch's deterministic policy.
    """
    files = sorted((Path(out) / "actors").glob("epoch_*.pt"))
    if not files:
        raise ValueError(f"{Path(out) / 'actors'} holds no kept actors; train with keep_last_actors=K")
    agents = {}
    for path in files:
        agent = load_run_agent(out, "last")
        agent.actor.load_state_dict(torch.load(path, weights_only=True))
        agents[int(path.stem.split("_")[1])] = agent
    return agents


def average_actor_states(states: list[dict]) -> dict:
    """The weight mean of actor state_dicts of the same sizes and masks (the masks and integer buffers as they are),
    or a ValueError naming the first that differs from ``states[0]``. Not in the thesis: stochastic weight averaging
    (Izmailov et al. 2018), docs/learning_hockey.md sections 14-15."""
    if not states:
        raise ValueError("averaging actors needs at least one")
    first = states[0]
    masks = [key for key in first if not first[key].is_floating_point() or key.startswith("mask")]
    for k, state in enumerate(states[1:], 1):
        if set(state) != set(first) or any(state[key].shape != first[key].shape for key in first):
            raise ValueError(f"agent {k}'s actor has other sizes than agent 0's: weights cannot be averaged")
        if any(not torch.equal(state[key], first[key]) for key in masks):
            raise ValueError(f"agent {k}'s actor has other surviving units than agent 0's: weights cannot be averaged")
    return {
        key: value if key in masks else torch.stack([s[key] for s in states]).mean(0) for key, value in first.items()
    }


def weight_averaged_actor(agents) -> DDPG | SAC:
    """An agent whose actor's weights are the mean of ``agents``' actors' (same sizes and masks): the first agent,
    its actor replaced. Not in the thesis: averaging the kept actors of a run's last epochs (stochastic weight
    averaging, Izmailov et al. 2018, applied once after training) is a candidate remedy for the epoch-to-epoch swing
    of the hockey tasks, measured in docs/learning_hockey.md, section 14 (``policy_average_epochs`` averages during
    training, section 15). The averaged policy is not the mean of the policies: it is one network, evaluated like any
    other."""
    agents = list(agents)
    if not agents:
        raise ValueError("weight_averaged_actor needs at least one agent")
    mean = average_actor_states([agent.actor.state_dict() for agent in agents])
    averaged = copy.deepcopy(agents[0])
    averaged.actor.load_state_dict(mean)
    return averaged


def load_run_agent(out: str | Path, which: str | int = "best") -> DDPG | SAC:
    """An agent saved by a run (a DDPG or a SAC): ``'best'``, ``'last'`` or a rewind epoch 0, 1, 2.

    The checkpoint must belong to the run: its task, observation size and hidden sizes are
    checked against ``run.json`` (a ``best`` pair copied from another run is refused).
    """
    ckpt = Path(out) / "checkpoints"
    if which == "last":
        stem = latest_state(out)
        if stem is None:
            raise ValueError(f"{out} has no complete epoch checkpoint")
    elif isinstance(which, int) and not isinstance(which, bool):
        if which not in REWIND_EPOCHS:
            raise ValueError(f"epoch checkpoints exist for epochs {REWIND_EPOCHS}, got {which}")
        stem = ckpt / f"epoch_{which:03d}"
    elif which == "best":
        stem = ckpt / "best"
    else:
        raise ValueError(f"which must be 'best', 'last' or one of {REWIND_EPOCHS}, got {which!r}")
    agent, meta = load_agent_with_metadata(stem)
    _check_belongs_to_run(out, stem, agent, meta)
    return agent


def _check_belongs_to_run(out: str | Path, stem: Path, agent: DDPG | SAC, meta: dict) -> None:
    """ValueError naming both files if the checkpoint ``stem`` was not written by the run of ``out``."""
    saved = read_run_spec(out)
    config = saved.get("config", {}) if isinstance(saved.get("config"), dict) else {}
    task = saved.get("task")
    expected = {
        "task": task,
        "hidden": config.get("hidden"),
        "critic hidden": config.get("critic_hidden") or config.get("hidden"),
    }
    found = {
        "task": meta.get("run", {}).get("task", task),
        "hidden": list(agent.actor.hidden),
        "critic hidden": list(agent.critic.hidden),
    }
    if task in TASKS:
        expected["observation size"] = len(TASKS[task]().observation_low)
        found["observation size"] = agent.obs_dim
    wrong = [
        f"{key} {found[key]!r} there, {expected[key]!r} in run.json"
        for key in expected
        if expected[key] is not None and _comparable(found[key]) != _comparable(expected[key])
    ]
    if wrong:
        raise ValueError(
            f"checkpoint {stem}.json does not belong to the run in {Path(out) / 'run.json'}: " + "; ".join(wrong)
        )


def _comparable(value):
    """Tuples and lists compare alike (JSON has only lists)."""
    return list(value) if isinstance(value, (list, tuple)) else value
