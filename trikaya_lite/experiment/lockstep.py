"""Lockstep multi-seed training: K seeds of one branch in one process (docs/speed.md, "Lockstep").

``train_lockstep(config, out, seeds=[0, ..., 7])`` runs Algorithm 4.1 (with Algorithm 4.3 as LEARN)
for K agents of the same shape at once: the K environments step together, and the K networks are
stacked along a leading axis, so one numpy call does the work of K. Each seed keeps everything
the plain :class:`~trikaya_lite.experiment.train.Trainer` gives it (its agent and its seed's
initialisation, replay buffer, noise, warm-up generator and training environment; built by a
``Trainer``, so the random streams are the plain path's, not re-invented ones), and its folder
``out/seed_<k>`` receives what ``train(config, out/seed_<k>, seed=k)`` writes: run.json,
log.csv/log.jsonl, checkpoints epoch_000..002, best and last_epoch_NNNN.

The update is :class:`trikaya_lite.fast.numpy_update.NumpyDDPGUpdate` (Eqs. 3.10, 3.42-3.45)
over the K agents, the update a plain ``update_backend='numpy'`` run makes with K = 1: the matrix
products go through ``np.matmul`` on [K, ...] stacks, and Adam and Polyak are elementwise. This
module keeps only the loop: sharing the replay buffers, exploring, storing, writing back.
Exploration is the numpy forward pass of ``DDPG.explore`` (numpy backend) for all seeds at once,
evaluation the arithmetic of ``DDPG.frozen_policy`` batched. So a seed's numbers are those of the plain
``update_backend='numpy'`` run, whatever K and whichever seeds share the batch: bit for bit where
BLAS takes the same kernel for a stacked and a single product (Intel Xeon), to ~1e-6 after 300
updates where it does not (OpenBLAS DYNAMIC_ARCH on AMD EPYC: 5.6e-6, logs 7e-8; see
``tests/test_lockstep.py`` and docs/reliability.md); ``benchmarks/lockstep_speed.py`` measured this against ``torch.func.vmap`` and batched torch
matmuls with autograd (docs/speed.md). A torch-backend run cannot be reproduced this way (torch
and numpy round differently, and training amplifies it: 7e-4 apart after 400 updates of
[100, 100]), so lockstep asks for ``update_backend='numpy'``, 'compiled'
(:mod:`trikaya_lite.fast.compiled_update`, whose loop over K keeps every seed's arithmetic its own on
every machine) or 'auto' (the default: compiled for small networks, numpy for large ones).

Why two epoch loops (``Trainer.collect``/``run_epoch`` and :class:`Lockstep`), not one over K >= 1:
the plain loop serves every run, SAC and torch-backend DDPG included, with one gymnasium env; the
lockstep loop needs K numpy-backend DDPG agents (stacked networks, shared replay arrays) and a
vectorised env. One loop over K would either force plain runs through :class:`BatchedDDPG` (which
cannot hold SAC or the torch update) or keep a per-agent branch inside it, i.e. the same two paths
in one function. So :class:`Lockstep` mirrors ``Trainer`` step for step and reuses its pieces (the
seeds' ``Trainer`` objects build the agents, envs and random streams and write the folders), and the
tests check that one seed in lockstep is the plain run.

Resume: every seed restarts from its own last complete epoch; seeds that are behind (an
interruption while the K checkpoints of an epoch were being written) run alone in lockstep until
they catch up, which gives the same numbers (to the same proviso) because a seed's arithmetic does
not depend on K.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from ..agents import DDPG, DDPGConfig
from ..agents.networks import actor_forward
from ..fast import VectorManifoldEnv, resolve_update_backend, supports_vector
from ..fast.numpy_update import KERNELS, NumpyDDPGUpdate
from ..metrics import EpisodeRecord, compute_metrics
from .evaluate import rollout_vector
from .folders import checked_dir, locked
from .logs import ResourceMeter
from .train import (
    RunSpec,
    Trainer,
    TrainResult,
    _progress,
    check_keep_last_actors,
    diverged,
    epoch_row,
    fit,
    learn_phase,
    vector_eval_env,
)

__all__ = [
    "BatchedDDPG",
    "Lockstep",
    "check_alike",
    "check_seeds",
    "lockstep_config",
    "run_jobs_in_lockstep",
    "train_lockstep",
]

REPLAY_FIELDS = ("obs", "action", "reward", "next_obs", "terminated")
LOCKSTEP_BACKENDS = (*KERNELS, "auto")  # backends whose K-agent update lockstep can stack: NumpyDDPGUpdate's kernels


def _spec_without_seed(agent: DDPG) -> dict:
    spec = agent.spec()
    del spec["seed"]
    return spec


def _shapes(agent: DDPG) -> dict:
    return {net: {k: tuple(t.shape) for k, t in getattr(agent, net).state_dict().items()} for net in DDPG.NETWORKS}


def check_alike(agents: list[DDPG]) -> None:
    """Lockstep needs DDPG agents of one shape and one config (seeds aside), or this ValueError says who differs."""
    if not agents:
        raise ValueError("lockstep needs at least one agent")
    if not all(isinstance(a, DDPG) for a in agents):
        raise ValueError(f"lockstep supports DDPG agents only, got {[type(a).__name__ for a in agents]}")
    first = agents[0]
    for k, agent in enumerate(agents[1:], start=1):
        if _shapes(agent) != _shapes(first):
            raise ValueError(
                f"lockstep needs agents of one shape: agent #{k} (seed {agent.seed}) has actor "
                f"{_shapes(agent)['actor']}, agent #0 (seed {first.seed}) {_shapes(first)['actor']}; "
                f"critics {_shapes(agent)['critic']} and {_shapes(first)['critic']}"
            )
        if _spec_without_seed(agent) != _spec_without_seed(first):
            raise ValueError(
                f"lockstep needs agents of one config: agent #{k} (seed {agent.seed}) has "
                f"{_spec_without_seed(agent)}, agent #0 (seed {first.seed}) {_spec_without_seed(first)}"
            )


class BatchedDDPG:
    """K DDPG agents of one shape trained as one: the loop's side of lockstep (replay, exploration, write-back).

    The update is :class:`~trikaya_lite.fast.numpy_update.NumpyDDPGUpdate` over the K agents
    (stacked copies of their networks and Adam states). This class takes over the agents'
    replay buffers (``agent.replay`` arrays become views of one [K, ...] buffer; each buffer keeps
    its own sampling generator), draws each seed's minibatch, explores with each seed's noise,
    and :meth:`write_back` puts the networks, Adam states, update counts and last losses into the
    agents, which are then what K separate runs would hold (for evaluation, checkpoints).
    """

    def __init__(self, agents: list[DDPG]):
        check_alike(agents)
        first = agents[0]
        self.agents, self.config = list(agents), first.config
        self.action_scale = first.action_scale
        updates = {agent.updates for agent in agents}
        if len(updates) != 1:
            raise ValueError(f"lockstep needs agents with one update count, got {sorted(updates)}")
        # reads each agent's (synchronised) Adam state; the kernel is the config's (numpy, compiled, auto resolved)
        kernel = resolve_update_backend(
            self.config.update_backend, first.actor.hidden, first.critic.hidden, self.config.td3
        )
        self.numpy_update = NumpyDDPGUpdate(self.agents, kernel=kernel)
        self.updates = updates.pop()
        self.last_losses = [{k: float(v) for k, v in agent.last_losses.items()} for agent in agents]
        self._share_replay()

    def _share_replay(self) -> None:
        """One [K, capacity, ...] array per replay field; each agent's buffer becomes a view of row k."""
        replays = [agent.replay for agent in self.agents]
        where = {(r.position, r.size) for r in replays}
        if len(where) != 1:
            raise ValueError(f"lockstep needs replay buffers filled alike, got (position, size) {sorted(where)}")
        self.replays = replays
        for name in REPLAY_FIELDS:
            shared = np.stack([getattr(r, name) for r in replays])
            setattr(self, name, shared)
            for k, r in enumerate(replays):
                setattr(r, name, shared[k])

    @property
    def size(self) -> int:
        return len(self.agents)

    # ------------------------------------------------------------------ acting and storing
    def policy(self, obs: np.ndarray) -> np.ndarray:
        """alpha_k = pi_theta_k(s_k) for all seeds at once (Eq. 3.39): obs [K, d] -> [K, a] float64."""
        return self.numpy_update.policy(obs)

    def frozen_policy(self, repeats: int = 1):
        """Every seed's deterministic policy, each for ``repeats`` consecutive rows: obs [K r, d] -> [K r, a].

        For the evaluation (the weights do not change during it): seed k acts on rows k r ... k r + r - 1.
        """
        update = self.numpy_update
        arrays = update.policy_arrays(repeats)

        def policy(obs):
            return actor_forward(update.normalize(np.asarray(obs, dtype=np.float32)), *arrays)

        return policy

    def explore(self, obs: np.ndarray) -> np.ndarray:
        """Behaviour actions clip(pi_k(s_k) + eps_k) with each seed's own noise (Algorithm 4.3, line 9).

        ``NumpyDDPGUpdate.explore``, the call ``DDPG.explore`` makes on the numpy and compiled backends.
        """
        noise = np.stack([agent.noise() for agent in self.agents])
        return self.numpy_update.explore(obs, noise, self.action_scale)

    def store(self, obs, action, reward, next_obs, terminated) -> None:
        """Put transition k into replay buffer k (Algorithm 4.3, line 19), as ``DDPG.store`` does."""
        values = (("obs", obs), ("action", action), ("reward", reward), ("next_obs", next_obs))
        if not all(np.isfinite(value).all() for _, value in values):
            for name, value in values:
                bad = ~np.isfinite(np.reshape(value, (self.size, -1))).all(axis=1)
                if bad.any():
                    k = int(np.argmax(bad))
                    raise ValueError(
                        f"transition {name} of seed {self.agents[k].seed} must be finite, got {value[k]!r}"
                    )
        i = self.replays[0].position
        self.obs[:, i], self.action[:, i] = obs, action
        self.reward[:, i] = np.asarray(reward) * self.agents[0].config.reward_scale  # one config for all seeds
        self.next_obs[:, i], self.terminated[:, i] = next_obs, terminated
        for r in self.replays:
            r.position = (i + 1) % r.capacity
            r.size = min(r.size + 1, r.capacity)

    def ready(self) -> bool:
        return self.agents[0].ready()

    # ------------------------------------------------------------------ learning
    def update(self) -> None:
        """One DDPG update per seed (Algorithm 4.3, lines 20-24), each on a minibatch from its own buffer.

        Each seed draws its minibatch with its own generator; the update itself (Eqs. 3.10,
        3.42-3.45) is :meth:`NumpyDDPGUpdate.update_indexed` on the shared replay arrays.
        """
        idx = np.stack([r.sample_indices(self.config.batch_size) for r in self.replays])
        sources = {name: getattr(self, name) for name in REPLAY_FIELDS}
        losses = self.numpy_update.update_indexed(sources, idx, self.updates)
        if self.updates % self.config.policy_delay:  # TD3: no actor step; the log keeps its last loss, as DDPG's
            for new, old in zip(losses, self.last_losses):
                if "actor" in old:
                    new["actor"] = old["actor"]
        self.last_losses = losses
        self.updates += 1

    def write_back(self) -> None:
        """Networks, Adam states, update counts and last losses into the K agents."""
        nets = self.numpy_update.nets
        for k, agent in enumerate(self.agents):
            state = agent.state_dict(optimizers=False)
            for name in agent.network_names:  # with TD3's twin critics also Q_phi_2 and its target
                state[name] = nets[name].network_state(k, state[name])
            state["actor_optim"], state["critic_optim"] = self.numpy_update.optimizer_states(
                k, agent.actor_optim.state_dict(), agent.critic_optim.state_dict()
            )
            state["updates"] = self.updates
            agent.load_state_dict(state)
            agent.last_losses = dict(self.last_losses[k])

    def parameters_finite(self) -> list[bool]:
        nets = self.numpy_update.nets.values()
        return [all(np.isfinite(net.flat[k]).all() for net in nets) for k in range(self.size)]


class Lockstep:
    """The trainers of K seeds and the steps of Algorithm 4.1 for all of them at once.

    Each step is its :class:`~trikaya_lite.experiment.train.Trainer` counterpart with a loop over
    seeds where a seed has its own random stream (warm-up actions, noise, replay draws, resets)
    and one batched call where it has not (policy, update).
    """

    def __init__(self, trainers: list[Trainer]):
        self.trainers = list(trainers)
        specs = {json.dumps({**t.spec.to_dict(), "seed": None}, sort_keys=True) for t in self.trainers}
        if len(specs) > 1:
            raise ValueError(f"lockstep needs one run spec apart from the seed, got {len(specs)}: {sorted(specs)}")
        self.batched = BatchedDDPG([t.agent for t in self.trainers])
        self.config: DDPGConfig = self.trainers[0].spec.config
        self.quiet = self.trainers[0].quiet
        self.meter = ResourceMeter()
        # the task's vectorised env when it has one (K training copies drawing from the seeds' own
        # generators, K x episodes_per_test evaluation copies): the same numbers, one call per step
        spec, task = self.trainers[0].spec, self.trainers[0].env.task
        self.train_vector = self.eval_vector = None
        if len(self.trainers) > 1 and supports_vector(task, spec.backend):  # one copy: a plain env is faster
            self.train_vector = VectorManifoldEnv(
                task,
                len(self.trainers),
                spec.backend,
                spec.csm,
                generators=[t.env.np_random for t in self.trainers],
                atacom_rate=spec.atacom_rate,
            )
            self.eval_vector = vector_eval_env(spec, copies=len(self.trainers))

    def collect(self, steps: int, learn: bool, desc: str) -> None:
        """LEARN (Algorithm 4.3, lines 6-19) for every seed, as ``Trainer.collect``: ``steps`` env steps each.

        Actions: each seed's noisy policy (line 9, :meth:`BatchedDDPG.explore`) or its uniform warm-up draws;
        ATACOM (lines 10-17) runs inside each ``env.step``; transition k goes to replay buffer k
        (line 19); with ``learn``, every ``steps_per_fit`` steps are followed by as many updates.
        """
        cfg, batched = self.config, self.batched
        envs = self.train_vector if self.train_vector is not None else _EnvLoop([t.env for t in self.trainers])
        agents = batched.agents
        uniform = not learn and cfg.warmup_actions == "uniform"
        space = self.trainers[0].env.action_space
        low, high = space.low.astype(np.float64), space.high.astype(np.float64)
        obs, _ = envs.reset()
        for agent in agents:
            agent.noise.reset()
        bar = _progress(steps, desc, self.quiet, leave=False)
        for t in range(1, steps + 1):
            if uniform:
                action = np.stack([trainer.warmup_rng.uniform(low, high) for trainer in self.trainers])
            else:
                action = batched.explore(obs)
            try:
                next_obs, reward, terminated, truncated, _ = envs.step(action)
            except ValueError:  # the envs refuse non-finite actions: a seed's actor diverged, so say that
                finite = np.isfinite(action).all(axis=1)
                if not finite.all():
                    raise diverged(self.epoch, agents[int(np.argmin(finite))].seed) from None
                raise
            batched.store(obs, action, reward, next_obs, terminated)
            obs = next_obs
            done = terminated | truncated
            if done.any():
                obs[done] = envs.reset(options={"reset_mask": done})[0][done]
                for k in np.flatnonzero(done):
                    agents[k].noise.reset()
            if learn:
                fit(batched, t, cfg.steps_per_fit)
            if t % 250 == 0 or t == steps:
                bar.update(t - bar.n)
        bar.close()
        for trainer in self.trainers:
            trainer.env_steps += steps

    def evaluate(self) -> list:
        """Algorithm 4.2 for every seed: the deterministic policy on ``episodes_per_test`` episodes.

        Episode i of every seed starts from ``eval_env.reset(seed=eval_seed + i)``, the start states
        of :func:`trikaya_lite.experiment.evaluate`; the K rollouts step together, with one batched
        policy call (bit for bit ``DDPG.frozen_policy``) per step.
        """
        seed, gamma = self.trainers[0].spec.eval_seed, self.trainers[0].eval_env.task.gamma
        if self.eval_vector is not None:  # every seed's episodes side by side
            E = self.config.episodes_per_test
            records = rollout_vector(self.eval_vector, self.batched.frozen_policy(repeats=E), seed, episodes=E)
            return [compute_metrics(records[k * E : (k + 1) * E], gamma) for k in range(len(self.trainers))]
        envs = [t.eval_env for t in self.trainers]
        records = [[] for _ in envs]
        for i in range(self.config.episodes_per_test):
            obs = np.stack([env.reset(seed=seed + i)[0] for env in envs])
            steps = [([], [], []) for _ in envs]  # rewards, c, c_dq
            running = list(range(len(envs)))
            while running:
                action = self.batched.policy(obs)  # finished seeds' rows are computed and ignored
                still = []
                for k in running:
                    obs[k], reward, terminated, truncated, info = envs[k].step(action[k])
                    for log, value in zip(steps[k], (reward, info["c"], info["c_dq"])):
                        log.append(value)
                    if terminated or truncated:
                        outcome = {key: v for key, v in info.items() if key not in ("f", "g", "c", "c_dq")}
                        records[k].append(EpisodeRecord(*map(np.array, steps[k]), outcome))
                    else:
                        still.append(k)
                running = still
        return [compute_metrics(episodes, gamma) for episodes in records]

    def run_epoch(self, epoch: int) -> list[dict]:
        """Epoch 0: warm-up and the untrained agents' metrics; epoch i: LEARN, then metrics (Algorithm 4.1).

        One log row per seed, as ``Trainer.run_epoch`` writes it; the machine columns (wall time,
        CPU, memory) are those of the whole lockstep epoch.
        """
        self.epoch = epoch  # for error messages
        self.meter.start()
        t0 = time.perf_counter()
        learn_phase(self, epoch, self.config)
        if epoch > 0:
            self.batched.write_back()
            for agent, finite in zip(self.batched.agents, self.batched.parameters_finite()):
                if not finite:
                    raise diverged(epoch, agent.seed)
        t1 = time.perf_counter()
        metrics = self.evaluate()
        t2 = time.perf_counter()
        machine = self.meter.stop()
        return [
            epoch_row(epoch, result, trainer, machine, (t0, t1, t2)) for trainer, result in zip(self.trainers, metrics)
        ]


class _EnvLoop:
    """K plain envs behind the calls of a ``VectorManifoldEnv`` (for tasks without a vectorised version)."""

    def __init__(self, envs: list):
        self.envs = envs

    def reset(self, options: dict | None = None):
        mask = np.ones(len(self.envs), bool) if options is None else options["reset_mask"]
        obs = np.stack(
            [env.reset()[0] if reset else np.zeros(env.observation_space.shape) for env, reset in zip(self.envs, mask)]
        )
        return obs, {}

    def step(self, actions: np.ndarray):
        results = [env.step(action) for env, action in zip(self.envs, actions)]
        obs, reward, terminated, truncated, _ = zip(*results)
        return np.stack(obs), np.array(reward), np.array(terminated), np.array(truncated), {}


def lockstep_config(config: DDPGConfig | str | None = None) -> DDPGConfig:
    """The config of a lockstep run: a DDPGConfig with ``update_backend`` 'auto' (the default), 'numpy' or 'compiled'.

    A preset name (None: the default preset) is that preset's config; a DDPGConfig must name one of
    them. Lockstep computes the numpy update (or its compiled loop, fast/compiled_update.py) for K
    agents at once, and a torch-backend run's rounding differs.
    """
    from .presets import default_preset, preset_config

    if config is None or isinstance(config, str):
        return preset_config(config or default_preset())
    if not isinstance(config, DDPGConfig):
        what = f"config must be a DDPGConfig or a preset name, got {type(config).__name__}"
        raise ValueError(f"lockstep supports DDPG only: {what}")  # noqa: TRY004 - the CLI reports ValueErrors
    if config.update_backend not in LOCKSTEP_BACKENDS:
        raise ValueError(
            f"lockstep trains with the numpy update (fast/numpy_update.py) batched over seeds, so "
            f"config.update_backend must be one of {LOCKSTEP_BACKENDS}, got {config.update_backend!r}; "
            f"the torch update rounds differently and a lockstep run could not reproduce it"
        )
    check_own_actor(config)
    return config


def check_own_actor(config: DDPGConfig) -> None:
    """A ValueError unless ``config`` evaluates each epoch's own actor: lockstep has no ``policy_average_epochs``."""
    if config.policy_average_epochs != 1:
        raise ValueError(
            f"lockstep evaluates each seed's own actor; policy_average_epochs={config.policy_average_epochs} "
            f"(the weight mean of the last epochs' actors) has the plain path only: run without lockstep"
        )


def run_jobs_in_lockstep(jobs: dict, epoch: Callable[[], None]) -> dict:
    """Run every ``job(wait)`` in a thread of its own; each ``wait()`` is one shared ``epoch()``.

    ``wait()`` blocks until every job has called it; then ``epoch()`` runs once (in the last thread
    to arrive) and all go on. The jobs must call ``wait`` equally often (IMP of K seeds of one shape
    does: its stop rule reads unit counts). Returns {key: the job's result}. A job's own error is
    raised here first (the others then see only a broken barrier); jobs that wait for another epoch
    after the others finished raise a RuntimeError naming them instead of waiting forever.

    A finishing job does not break the barrier itself: a job just released from its last ``wait``
    may not have woken yet, and breaking the barrier then would fail it. This thread watches instead.
    """
    import threading

    barrier = threading.Barrier(len(jobs), action=epoch)
    results, errors, finished = {}, {}, []

    def run(key, job):
        try:
            results[key] = job(barrier.wait)
            finished.append(key)
        except BaseException as error:  # noqa: BLE001 - re-raised below, in the caller's thread
            errors[key] = error
            barrier.abort()  # the others must not wait for a job that has failed

    threads = {key: threading.Thread(target=run, args=(key, job), daemon=True) for key, job in jobs.items()}
    for thread in threads.values():
        thread.start()
    stranded = []
    while True:
        alive = [key for key, thread in threads.items() if thread.is_alive()]
        if not alive:
            break
        if finished and not stranded and barrier.n_waiting == len(alive):
            stranded = alive  # they wait for an epoch that the finished jobs will never join
            barrier.abort()
        threads[alive[0]].join(timeout=0.05)
    own = [e for e in errors.values() if not isinstance(e, threading.BrokenBarrierError)]
    if own:
        raise own[0]
    if stranded:
        raise RuntimeError(
            f"jobs {stranded} waited for another epoch after jobs {finished} had finished: "
            f"they called wait() unequally often"
        )
    if errors:
        raise next(iter(errors.values()))
    return results


def check_seeds(seeds) -> list[int]:
    """``seeds`` as a list of distinct integers >= 0, or a ValueError naming what is wrong."""
    try:
        seeds = list(seeds)
    except TypeError:
        raise ValueError(f"seeds must be a list of integers >= 0, got {seeds!r}") from None
    if not seeds:
        raise ValueError("seeds is empty: lockstep needs at least one seed")
    bad = [s for s in seeds if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0]
    if bad:
        raise ValueError(f"seeds must be integers >= 0, got {bad!r} in {seeds!r}")
    twice = sorted({int(s) for s in seeds if seeds.count(s) > 1})
    if twice:
        raise ValueError(f"seeds must be distinct, got {twice} more than once in {seeds!r}")
    return [int(s) for s in seeds]


def train_lockstep(
    config: DDPGConfig | str | None = None,
    out: str | Path | None = None,
    seeds=(0,),
    *,
    task: str = "circular_track",
    backend: str = "pymunk",
    csm: bool = True,
    eval_seed: int = 12345,
    quiet: bool | None = None,
    overwrite: bool = False,
    resume: bool = True,
    initialize: Callable[[int, DDPG], None] | None = None,
    folder: str = "seed_{seed}",
    desc: str | None = None,
    atacom_rate: str = "control",
    keep_last_actors: int = 0,
) -> dict[int, TrainResult]:
    """Train DDPG with ATACOM for several seeds in lockstep: Algorithm 4.1 (LEARN: Algorithm 4.3), resumable.

    Seed k's run is ``train(config, out / f"seed_{k}", seed=k, ...)``: the same files and, bit for
    bit, the same numbers (apart from the machine columns of the log, which are those of the
    whole lockstep epoch); ``config`` as in :func:`lockstep_config`.
    ``initialize(seed, agent)`` may change each fresh agent before epoch 0 (e.g. install that
    seed's ticket), also on resume; all agents must end up with one shape. Every seed resumes
    from its own last complete epoch. ``folder`` names seed k's run folder inside ``out``
    (``folder.format(seed=k)``; the pipeline's ``"seed_{seed}/ticket"``), ``desc`` the progress bar.
    ``keep_last_actors=K`` keeps each seed's last K actors as :func:`~.train.train` does (the protocol's score).
    Returns {seed: TrainResult}.
    """
    from ..run_mode import running_as_test

    seeds = check_seeds(seeds)
    config = lockstep_config(config)
    keep_last_actors = check_keep_last_actors(keep_last_actors, out)
    quiet = running_as_test() if quiet is None else quiet
    trainers = []
    for seed in seeds:
        spec = RunSpec(
            config=config,
            task=task,
            backend=backend,
            csm=csm,
            seed=seed,
            eval_seed=int(eval_seed),
            atacom_rate=atacom_rate,
        )
        trainer = Trainer(spec, None if out is None else Path(out) / folder.format(seed=seed), quiet)
        trainer.keep_last_actors = keep_last_actors
        if initialize is not None:
            initialize(seed, trainer.agent)
        trainers.append(trainer)
    check_alike([t.agent for t in trainers])  # before anything is written
    with ExitStack() as stack:
        for trainer in trainers:  # each seed folder has one writer, as a plain run's
            if trainer.out is not None:
                stack.enter_context(locked(checked_dir(trainer.out, "out"), "run folder"))
        starts = [trainer.start(overwrite, resume) for trainer in trainers]
        bar = _progress(
            config.epochs + 1, desc or f"epochs, {len(seeds)} seeds in lockstep", quiet, initial=min(starts)
        )
        group = None
        for epoch in range(min(starts), config.epochs + 1):
            active = [trainer for trainer, start in zip(trainers, starts) if start <= epoch]
            if group is None or group.trainers != active:  # seeds that were behind have caught up
                group = Lockstep(active)
            rows = group.run_epoch(epoch)
            for trainer, row in zip(active, rows):
                trainer.end_epoch(row)
            bar.set_postfix(J=f"{np.mean([r['J'] for r in rows]):.2f}", C_max=f"{max(r['C_max'] for r in rows):.1e}")
            bar.update(1)
        bar.close()
    return {seed: TrainResult(t.agent, t.history, t.best, t.out) for seed, t in zip(seeds, trainers)}
