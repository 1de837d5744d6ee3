"""DDPG on the constraint manifold, in one file (thesis Sections 3.1.4 and 3.2.3).

The actor outputs the tangent coordinate alpha = pi_theta(s) (Eq. 3.39); ATACOM turns it into a
feasible acceleration inside the environment (Eq. 3.40), so to the agent the manifold is simply
part of the dynamics and DDPG is unchanged:

    critic:  L(phi)   = E[(Q_phi(s, alpha) - y)^2]                                 (Eq. 3.44)
             y        = r + gamma (1 - terminated) Q_phi'(s_k, pi_theta'(s_k))     (Eq. 3.45)
    actor:   L(theta) = -E[Q_phi(s, pi_theta(s))]                                  (Eqs. 3.42-3.43)
    targets: phi' <- tau phi + (1 - tau) phi',  theta' <- tau theta + (1 - tau) theta'   (Eq. 3.10)

Three options, off by default, turn it into TD3 (Fujimoto et al. 2018; not in the thesis): a twin critic
whose smaller target value enters y (``twin_critics``), a clipped Gaussian on the target action
(``target_noise``, ``target_noise_clip``: target policy smoothing) and an actor and target update only
every ``policy_delay``-th critic update. They have the torch update here and the numpy one
(:mod:`trikaya_lite.fast.numpy_update`), not the compiled kernel.

Observations are min-max normalised to [-1, 1] with the environment's finite bounds before
they enter either network (Algorithm 4.1, line 4); the replay buffer keeps them raw.

Every hyper-parameter lives in :class:`DDPGConfig`, whose defaults are Table 5.2 (the budget
fields there are read by :func:`trikaya_lite.experiment.train`).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
import torch

from .actor_critic import ActorCriticAgent, ActorCriticConfig, check_bounds, check_positive, check_shapes
from .networks import Actor, Critic, numpy_policy
from .noise import make_noise
from .replay import ReplayBuffer

__all__ = ["DDPGConfig", "DDPG", "TD3_OPTIONS"]

LEARNING_RATES = (5e-3, 1e-3, 5e-4)  # the set of Table 5.2
TD3_BACKENDS = ("auto", "numpy", "torch")  # the updates TD3's options have (not the compiled kernel)
# TD3's settings in Fujimoto et al. (2018), for actions in [-1, 1]: what `--td3` turns on
TD3_OPTIONS = {"twin_critics": True, "target_noise": 0.2, "target_noise_clip": 0.5, "policy_delay": 2}


@dataclass
class DDPGConfig(ActorCriticConfig):
    """DDPG and training hyper-parameters; defaults are Table 5.2 (Full Dense column).

    The shared fields (networks, optimisation, replay, budget) and their meaning are
    :class:`~trikaya_lite.agents.actor_critic.ActorCriticConfig`'s; DDPG's 'policy' warm-up adds the
    exploration noise. DDPG's own fields: the exploration ``noise`` ('gaussian' with ``noise_sigma``,
    or 'ou' with ``ou_theta``, ``ou_dt``) and ``preactivation_penalty`` lambda (not in Table 5.2, 0
    there), which adds lambda * mean(z^2) on the actor's pre-tanh output z to L_actor and keeps tanh
    out of its float32 saturation (where its gradient is exactly 0); docs/ddpg_and_experiments.md says why.
    TD3's options (not in the thesis; off by default): ``twin_critics`` learns Q_phi_1 and Q_phi_2 and takes the
    smaller target value in y, ``target_noise`` sigma' > 0 adds clip(eps', -c, c), eps' ~ N(0, sigma'^2), with
    c = ``target_noise_clip``, to the target action, and ``policy_delay`` d makes the actor and target step
    on every d-th update only; they have the torch and the numpy update (``update_backend`` 'torch', 'numpy' or
    'auto', which then takes numpy), not the compiled kernel.
    ``update_backend`` names the implementation of the update (Eqs. 3.10, 3.42-3.45) that the training
    harness attaches (:func:`trikaya_lite.fast.accelerate`): 'auto' (the default: the tested-equal numpy
    or compiled update, whichever is cheaper for the networks' size), 'numpy', 'compiled', or 'torch',
    this file's :meth:`DDPG.update`. A DDPG built by hand runs this file's update.
    """

    # optimisation (not in Table 5.2; 0 there)
    preactivation_penalty: float = 0.0
    # exploration
    noise: str = "gaussian"
    noise_sigma: float = 0.2
    ou_theta: float = 0.15
    ou_dt: float = 0.01
    # TD3 (Fujimoto et al. 2018; not in the thesis): all off is DDPG
    twin_critics: bool = False
    target_noise: float = 0.0
    target_noise_clip: float = 0.5
    policy_delay: int = 1
    # implementation (not in the thesis): the fastest tested update, which the harness attaches
    update_backend: str = "auto"

    def __post_init__(self):
        super().__post_init__()
        for name in ("noise_sigma", "ou_dt"):
            value = getattr(self, name)
            if not (name == "noise_sigma" and value == 0):
                check_positive(name, value)
        if not (
            isinstance(self.preactivation_penalty, (int, float))
            and math.isfinite(self.preactivation_penalty)
            and self.preactivation_penalty >= 0
        ):
            raise ValueError(f"preactivation_penalty must be a finite number >= 0, got {self.preactivation_penalty!r}")
        if self.noise not in ("gaussian", "ou"):
            raise ValueError(f"noise must be 'gaussian' or 'ou', got {self.noise!r}")
        if not isinstance(self.twin_critics, bool):
            raise ValueError(f"twin_critics must be True or False, got {self.twin_critics!r}")
        if not (isinstance(self.target_noise, (int, float)) and math.isfinite(self.target_noise)):
            raise ValueError(f"target_noise must be a finite number >= 0, got {self.target_noise!r}")
        if self.target_noise:
            check_positive("target_noise", self.target_noise)
        check_positive("target_noise_clip", self.target_noise_clip)
        if not (
            isinstance(self.policy_delay, int) and not isinstance(self.policy_delay, bool) and self.policy_delay >= 1
        ):
            raise ValueError(f"policy_delay must be an integer >= 1, got {self.policy_delay!r}")
        if self.td3 and self.update_backend not in TD3_BACKENDS:
            raise ValueError(
                f"twin_critics, target_noise and policy_delay (TD3) have the torch and the numpy update; "
                f"update_backend must be one of {TD3_BACKENDS} ('auto' takes numpy), got {self.update_backend!r}"
            )

    @property
    def td3(self) -> bool:
        """True when any of TD3's three options is on."""
        return self.twin_critics or self.target_noise > 0 or self.policy_delay > 1


class DDPG(ActorCriticAgent):
    """Actor, critic, their targets, two Adam optimisers, the replay buffer and the noise.

    ``seed`` fixes the network initialisation, the replay sampling and the noise (three
    independent streams from one ``numpy.random.SeedSequence``). Single-threaded, the same seed
    gives bit-identical parameters after any number of updates.

    Shared with the other algorithm (:class:`~trikaya_lite.agents.actor_critic.ActorCriticAgent`):
    ``for_env``, ``normalize`` (Algorithm 4.1, line 4), ``store``, ``ready``, ``optimize`` /
    ``optimize_actor_parameters`` (one optimiser step), ``polyak_update`` (Eq. 3.10) and
    ``rng_state``/``set_rng_state``.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        obs_low,
        obs_high,
        config: DDPGConfig | None = None,
        seed: int = 0,
        action_scale: float = 1.0,
    ):
        self.config = cfg = config if config is not None else DDPGConfig()
        self.obs_dim, self.action_dim, self.seed = int(obs_dim), int(action_dim), int(seed)
        self.action_scale = float(action_scale)
        self.obs_low, self.obs_high = check_bounds(obs_low, obs_high, self.obs_dim)
        # a fourth child for TD3's target noise: spawn(4)'s first three are spawn(3)'s, so DDPG's streams stay
        init_seed, replay_seed, noise_seed, target_noise_seed = np.random.SeedSequence(self.seed).spawn(4)
        # Algorithm 4.1, line 4: s_norm = (s - centre) / half_range lies in [-1, 1] on the bounds
        self._centre = torch.as_tensor((self.obs_high + self.obs_low) / 2, dtype=torch.float32)
        self._half_range = torch.as_tensor((self.obs_high - self.obs_low) / 2, dtype=torch.float32)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(init_seed.generate_state(1)[0]))
            self.actor = Actor(obs_dim, action_dim, cfg.hidden, action_scale)
            self.critic = Critic(obs_dim, action_dim, cfg.critic_sizes, cfg.critic_action_layer)
            # drawn after the DDPG networks, so that a twin-critic agent's actor and Q_phi_1 are DDPG's
            critic2 = (
                Critic(obs_dim, action_dim, cfg.critic_sizes, cfg.critic_action_layer) if cfg.twin_critics else None
            )
        self.set_networks(self.actor, self.critic, critic2=critic2)
        self.target_rng = np.random.default_rng(target_noise_seed)
        self.replay = ReplayBuffer(cfg.replay_capacity, obs_dim, action_dim, seed=replay_seed)
        self.noise = make_noise(
            cfg.noise,
            action_dim,
            cfg.noise_sigma,
            seed=noise_seed,
            **({"theta": cfg.ou_theta, "dt": cfg.ou_dt} if cfg.noise == "ou" else {}),
        )
        self.updates = 0
        self.last_losses: dict[str, torch.Tensor | float] = {}

    def set_networks(
        self,
        actor: Actor,
        critic: Critic,
        actor_target: Actor | None = None,
        critic_target: Critic | None = None,
        critic2: Critic | None = None,
        critic2_target: Critic | None = None,
    ) -> None:
        """Install (new) networks, e.g. a sliced ticket: targets default to copies, Adam starts fresh.

        ``critic2`` (and its target) is Q_phi_2 of ``twin_critics``: required then, refused otherwise.
        """
        cfg = self.config
        if (critic2 is not None) != cfg.twin_critics:
            raise ValueError(f"critic2 is needed exactly when twin_critics is on (twin_critics={cfg.twin_critics})")
        self.actor, self.critic, self.critic2 = actor, critic, critic2
        self.actor_target = (copy.deepcopy(actor) if actor_target is None else actor_target).requires_grad_(False)
        self.critic_target = (copy.deepcopy(critic) if critic_target is None else critic_target).requires_grad_(False)
        self.critic2_target = (
            None
            if critic2 is None
            else (copy.deepcopy(critic2) if critic2_target is None else critic2_target).requires_grad_(False)
        )
        self.actor_optim = torch.optim.Adam(actor.parameters(), lr=cfg.actor_lr, fused=True)
        # one Adam over both critics is two: its state is per parameter
        critic_params = [*critic.parameters(), *(critic2.parameters() if critic2 is not None else ())]
        self.critic_optim = torch.optim.Adam(critic_params, lr=cfg.critic_lr, fused=True)
        self._actor_params = list(actor.parameters())
        self._polyak_pairs = self._parameter_pairs()

    @property
    def critics(self) -> tuple[Critic, ...]:
        """(Q_phi,), or (Q_phi_1, Q_phi_2) with ``twin_critics``: pruning treats them alike, as SAC's."""
        return (self.critic,) if self.critic2 is None else (self.critic, self.critic2)

    def spec(self) -> dict:
        """Everything needed to rebuild this agent (JSON-able)."""
        return {
            "obs_dim": self.obs_dim,
            "action_dim": self.action_dim,
            "obs_low": self.obs_low.tolist(),
            "obs_high": self.obs_high.tolist(),
            "config": self.config.to_dict(),
            "seed": self.seed,
            "action_scale": self.action_scale,
        }

    @classmethod
    def from_spec(cls, spec: dict) -> "DDPG":
        return cls(
            spec["obs_dim"],
            spec["action_dim"],
            spec["obs_low"],
            spec["obs_high"],
            DDPGConfig.from_dict(spec["config"]),
            spec["seed"],
            spec["action_scale"],
        )

    # ------------------------------------------------------------------ acting
    def act(self, obs) -> np.ndarray:
        """The deterministic policy alpha = pi_theta(s) (Eq. 3.39), for evaluation."""
        obs = self._check_obs(obs)
        with torch.inference_mode():
            return self.actor(self.normalize(torch.from_numpy(obs))).numpy().astype(np.float64)

    def frozen_policy(self):
        """A numpy copy of the current deterministic policy, obs -> alpha (Eqs. 3.39 and 4.10).

        Same float32 arithmetic as :meth:`act` (agrees to ~1e-6) at a fraction of the per-call
        cost; evaluation uses it, since the weights do not change during an evaluation. Takes one
        observation [d] or a batch [B, d] (row b bit for bit the policy of obs[b]).
        """
        a = self.actor
        return numpy_policy(
            [layer.weight.detach().numpy() for layer in (a.l1, a.l2, a.l3)],
            [layer.bias.detach().numpy() for layer in (a.l1, a.l2, a.l3)],
            a.mask1.numpy(),
            a.mask2.numpy(),
            self._centre.numpy(),
            self._half_range.numpy(),
            a.action_scale,
        )

    def explore(self, obs) -> np.ndarray:
        """Behaviour action alpha_k = clip(pi(s_k) + eps_k) (Algorithm 4.3, line 9)."""
        return np.clip(self.act(obs) + self.noise(), -self.action_scale, self.action_scale)

    # ------------------------------------------------------------------ learning
    def bellman_target(self, reward, next_obs_n, terminated) -> torch.Tensor:
        """y = r + gamma (1 - terminated) Q_phi'(s_k, pi_theta'(s_k)) (Eqs. 3.12 and 3.45).

        A terminated transition has no successor value; a truncated one (time limit) keeps it.
        ``next_obs_n`` is normalised. TD3's options: the target action gets clipped noise
        (``target_noise``) and, with ``twin_critics``, Q_phi' is min(Q_phi_1', Q_phi_2').
        """
        with torch.no_grad():
            next_action = self.target_action(next_obs_n)
            next_q = self.critic_target(next_obs_n, next_action)
            if self.critic2_target is not None:
                next_q = torch.minimum(next_q, self.critic2_target(next_obs_n, next_action))
            return reward + self.config.gamma * (1.0 - terminated) * next_q

    def target_action(self, next_obs_n) -> torch.Tensor:
        """pi_theta'(s_k), with ``target_noise`` sigma' > 0 TD3's smoothed clip(pi_theta'(s_k) + clip(eps', -c, c))."""
        action = self.actor_target(next_obs_n)
        cfg = self.config
        if not cfg.target_noise:
            return action
        eps = self.target_rng.standard_normal(action.shape, dtype=np.float32) * np.float32(cfg.target_noise)
        eps = np.clip(eps, -cfg.target_noise_clip, cfg.target_noise_clip)
        return torch.clamp(action + torch.from_numpy(eps), -self.action_scale, self.action_scale)

    def critic_loss(self, obs_n, action, target) -> torch.Tensor:
        """L_critic(phi) = mean (Q_phi(s, alpha) - y)^2 (Eqs. 3.11 and 3.44); twin critics: the sum of both."""
        loss = torch.mean((self.critic(obs_n, action) - target) ** 2)
        if self.critic2 is not None:
            loss = loss + torch.mean((self.critic2(obs_n, action) - target) ** 2)
        return loss

    def actor_loss(self, obs_n) -> torch.Tensor:
        """L_actor(theta) = -mean Q_phi(s, pi_theta(s)) (Eqs. 3.14 and 3.42) [+ lambda mean z^2].

        z is the pre-tanh output of Eq. 4.10c; the penalty term is there only when
        ``preactivation_penalty`` lambda > 0 (not in the thesis).
        """
        z = self.actor.pre_activation(obs_n)
        loss = -torch.mean(self.critic(obs_n, self.actor.squash(z)))
        penalty = self.config.preactivation_penalty
        return loss + penalty * torch.mean(z**2) if penalty else loss

    def update(self, batch: dict[str, torch.Tensor] | None = None) -> None:
        """One DDPG update on a minibatch from D: critic, then actor, then targets.

        Critic step on Eq. 3.44 with the target of Eq. 3.45, actor step on Eq. 3.42 (its gradient
        is Eq. 3.43) following the freshly updated critic, then the Polyak step of Eq. 3.10.
        During the first ``actor_delay`` updates only the critic learns. With ``policy_delay`` d > 1
        (TD3) the actor and the targets step on every d-th update only (the actor's Q is Q_phi_1's).
        """
        cfg = self.config
        batch = self.replay.sample(cfg.batch_size) if batch is None else batch
        obs_n, next_obs_n = self.normalize(batch["obs"]), self.normalize(batch["next_obs"])
        critic_loss = self.update_critic(obs_n, batch["action"], batch["reward"], next_obs_n, batch["terminated"])
        losses = {"critic": critic_loss}
        if self.updates % cfg.policy_delay == 0:
            if self.updates >= cfg.actor_delay:
                losses["actor"] = self.update_actor(obs_n)
            self.polyak_update()
        elif "actor" in self.last_losses:  # a delayed update keeps the actor's last loss in the log
            losses["actor"] = self.last_losses["actor"]
        self.updates += 1
        self.last_losses = losses

    def update_critic(self, obs_n, action, reward, next_obs_n, terminated) -> torch.Tensor:
        """One Adam step on L_critic (Eqs. 3.44-3.45); returns the loss before the step."""
        return self.optimize(
            self.critic_optim, self.critic_loss(obs_n, action, self.bellman_target(reward, next_obs_n, terminated))
        )

    def update_actor(self, obs_n) -> torch.Tensor:
        """One Adam step on L_actor (Eq. 3.42) with the gradient of Eq. 3.43, actor parameters only."""
        loss = self.actor_loss(obs_n)
        self.optimize_actor_parameters(loss)
        return loss.detach()

    def _parameter_pairs(self) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        pairs = [(getattr(self, f"{name}_target"), getattr(self, name)) for name in ("actor", "critic", "critic2")]
        pairs = [(target, source) for target, source in pairs if source is not None]
        targets = [p for target, _ in pairs for p in target.parameters()]
        sources = [p for _, source in pairs for p in source.parameters()]
        return targets, sources

    # ------------------------------------------------------------------ state
    NETWORKS = ("actor", "critic", "actor_target", "critic_target")
    TWIN_NETWORKS = (*NETWORKS, "critic2", "critic2_target")

    @property
    def network_names(self) -> tuple[str, ...]:
        """The networks a checkpoint holds: DDPG's four, and Q_phi_2 and its target with ``twin_critics``."""
        return self.TWIN_NETWORKS if self.config.twin_critics else self.NETWORKS

    def rng_state(self) -> dict:
        """Replay, exploration noise and (with ``target_noise``) the target-noise stream, JSON-able."""
        state = super().rng_state()
        if self.config.target_noise:
            state["target_noise"] = self.target_rng.bit_generator.state
        return state

    def set_rng_state(self, state: dict) -> None:
        super().set_rng_state(state)
        if self.config.target_noise:
            if "target_noise" not in state:
                raise ValueError("rng state has no 'target_noise' stream, but target_noise is on")
            self.target_rng.bit_generator.state = state["target_noise"]

    def state_dict(self, optimizers: bool = True) -> dict:
        """Network (and optionally optimiser) state as tensors: safe for ``torch.load(weights_only=True)``."""
        state = {name: getattr(self, name).state_dict() for name in self.network_names}
        state["updates"] = self.updates
        if optimizers:
            state["actor_optim"] = self.actor_optim.state_dict()
            state["critic_optim"] = self.critic_optim.state_dict()
        return state

    def load_state_dict(self, state: dict) -> None:
        """Load :meth:`state_dict` output; a different architecture raises a ValueError naming the shapes."""
        for name in self.network_names:
            if name not in state:
                raise ValueError(f"checkpoint has no {name!r} state (keys: {sorted(state)})")
            check_shapes(name, state[name], getattr(self, name).state_dict())
        for name in self.network_names:
            getattr(self, name).load_state_dict(state[name])
        if "actor_optim" in state:
            self.actor_optim.load_state_dict(state["actor_optim"])
            self.critic_optim.load_state_dict(state["critic_optim"])
        self.updates = int(state.get("updates", 0))

    def parameters_finite(self) -> bool:
        return all(torch.isfinite(p).all() for name in self.network_names for p in getattr(self, name).parameters())
