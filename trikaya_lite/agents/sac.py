"""Soft Actor-Critic on the constraint manifold, in one file (thesis Appendix A).

Like DDPG (:mod:`.ddpg`) the actor outputs the tangent coordinate alpha and ATACOM turns it into a
feasible acceleration inside the environment, so the algorithm is unchanged by the manifold. SAC
optimises the maximum-entropy objective (Eq. A.1) with a stochastic policy (Eq. A.2):

    policy:  u = mu_theta(s) + sigma_theta(s) eps,  eps ~ N(0, I),  a = sc_a tanh(u)          (Eq. A.2)
             log pi(a|s) = log N(u; mu, sigma^2) - sum_j log(sc_a (1 - tanh(u_j)^2))   (change of variables)
    critics: y = r + gamma (1 - terminated) (min_i Q_phi'_i(s_k, a_k) - alpha log pi(a_k|s_k)),
             a_k ~ pi(.|s_k)                                                          (Eq. A.4)
             L(phi_i) = E[(Q_phi_i(s, a) - y)^2],  i = 1, 2                    (soft Q of Eq. A.3)
    actor:   L(theta) = E[alpha log pi(a|s) - min_i Q_phi_i(s, a)],  a = sc_a tanh(mu + sigma eps)  (Eq. A.5)
    alpha:   L(alpha) = -E[alpha (log pi(a|s) + H_target)]     (Haarnoja et al. 2018b; not in the thesis)
    targets: phi'_i <- tau phi_i + (1 - tau) phi'_i                                      (Eq. 3.10)

A.5 is written with one Q_phi; the min over both critics is the usual choice (Haarnoja et al. 2018b,
MushroomRL's SAC that the thesis ran). There is no target actor. Evaluation (Algorithm 4.1) runs the
deterministic policy sc_a tanh(mu_theta(s)); the entropy metric E of Section 5.1.3 is MushroomRL's
``SACPolicy.entropy``: E = -mean_i log pi(a_i|s_i), a_i ~ pi(.|s_i), over the states s_i visited by the
evaluation episodes (the thesis names E but gives no formula; the ATACOM reference's ``compute_metrics``
calls exactly this).

Appendix A gives no hyper-parameters, so :class:`SACConfig` takes Table 5.2's (through the fields it
shares with :class:`~trikaya_lite.agents.DDPGConfig`) and, for the temperature, Haarnoja et al. 2018b:
learned alpha starting at 1 with Adam lr 3e-4 and target entropy -dim(A). The actor is the DDPG
actor's two masked hidden layers l1, l2 (Eq. 4.10a-b), so row pruning, OSMP/IMP and ticket slicing
work unchanged; only its head l3 outputs 2 dim(A) values: the mean mu and the log-std log sigma.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from .actor_critic import ActorCriticAgent, ActorCriticConfig, check_bounds, check_positive, check_shapes
from .networks import Actor, Critic, numpy_policy
from .noise import GaussianNoise
from .replay import ReplayBuffer

__all__ = ["DDPG_ONLY_FIELDS", "SAC", "SACConfig", "SquashedGaussianActor", "squashed_gaussian_log_prob"]

LOG_2 = math.log(2.0)
HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
# DDPGConfig fields that have no meaning for SAC (it explores by sampling its own policy, and the
# log-prob term already keeps tanh out of saturation); a preset's values for them are dropped
DDPG_ONLY_FIELDS = ("noise", "noise_sigma", "ou_theta", "ou_dt", "preactivation_penalty")


@dataclass
class SACConfig(ActorCriticConfig):
    """SAC and training hyper-parameters.

    The shared fields (networks, learning rates, batch, gamma, tau, replay, warm-up, budget; Table
    5.2's defaults) are :class:`~trikaya_lite.agents.actor_critic.ActorCriticConfig`'s; ``actor_delay`` (critic-only updates before the actor's
    first step) plays the role of MushroomRL's ``warmup_transitions``. The temperature alpha of
    Eqs. A.1-A.5 is learned when ``learn_alpha`` (starting at ``alpha``, Adam with ``alpha_lr``,
    towards ``target_entropy``; None means -dim(A)), else fixed at ``alpha``. ``log_std_min`` /
    ``log_std_max`` clamp the policy's log sigma (MushroomRL's defaults). The ATACOM reference's
    Circular Track SAC used alpha_lr 3e-3, target entropy -6 and 10,000 critic-only transitions.
    ``update_backend`` exists for the CLI's sake: SAC has the torch update only.
    """

    # entropy temperature (Eq. A.1; Haarnoja et al. 2018b)
    alpha: float = 1.0
    learn_alpha: bool = True
    alpha_lr: float = 3e-4
    target_entropy: float | None = None
    log_std_min: float = -20.0
    log_std_max: float = 2.0

    def __post_init__(self):
        super().__post_init__()
        for name in ("alpha", "alpha_lr"):
            check_positive(name, getattr(self, name))
        if not isinstance(self.learn_alpha, bool):
            raise ValueError(f"learn_alpha must be True or False, got {self.learn_alpha!r}")
        if self.target_entropy is not None and (
            isinstance(self.target_entropy, bool)
            or not isinstance(self.target_entropy, (int, float))
            or not math.isfinite(self.target_entropy)
        ):
            raise ValueError(f"target_entropy must be a finite number or None (-dim A), got {self.target_entropy!r}")
        if not (
            isinstance(self.log_std_min, (int, float))
            and isinstance(self.log_std_max, (int, float))
            and math.isfinite(self.log_std_min)
            and math.isfinite(self.log_std_max)
            and self.log_std_min < self.log_std_max
        ):
            raise ValueError(
                f"log_std_min < log_std_max must be finite numbers, got {self.log_std_min!r} and {self.log_std_max!r}"
            )
        if self.update_backend != "torch":
            raise ValueError(
                f"SAC has the torch update only; update_backend must be 'torch', "
                f"got {self.update_backend!r} (the numpy backend is DDPG's)"
            )

    @classmethod
    def from_preset(cls, preset: dict, **overrides) -> SACConfig:
        """A SACConfig from a preset written for DDPGConfig (``experiment.presets.PRESETS``).

        The preset's DDPG-only entries (exploration noise, pre-tanh penalty) are dropped; an
        override of one of them, or of an unknown field, raises a ValueError naming it. None
        overrides are ignored (as :func:`~trikaya_lite.experiment.preset_config` does).
        """
        changes = {k: v for k, v in overrides.items() if v is not None}
        ddpg_only = sorted(set(changes) & set(DDPG_ONLY_FIELDS))
        if ddpg_only:
            raise ValueError(f"{ddpg_only} are DDPG options; SAC explores by sampling its own policy")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ValueError(f"unknown SACConfig fields {unknown}")
        shared = {k: v for k, v in preset.items() if k in known}
        return cls(**{**shared, **changes})


# ---------------------------------------------------------------------- the squashed Gaussian policy
def squashed_gaussian_log_prob(
    u: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor, action_scale: float = 1.0
) -> torch.Tensor:
    """log pi(a|s) of a = sc_a tanh(u), u ~ N(mean, exp(log_std)^2), summed over action dimensions.

    Change of variables (the tanh correction of Eq. A.2's squashed Gaussian):
    log pi(a) = sum_j [log N(u_j; mean_j, sigma_j^2) - log(sc_a (1 - tanh(u_j)^2))], with the
    overflow-free identity log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)).
    """
    z = (u - mean) * torch.exp(-log_std)
    gaussian = -0.5 * z**2 - log_std - HALF_LOG_2PI
    log_jacobian = math.log(action_scale) + 2.0 * (LOG_2 - u - F.softplus(-2.0 * u))
    return torch.sum(gaussian - log_jacobian, dim=-1)


class SquashedGaussianActor(Actor):
    """pi_theta(.|s): the DDPG actor's masked hidden layers (Eq. 4.10a-b), a head for (mu, log sigma).

    ``l3`` has 2 dim(A) outputs: rows [0, dim A) give mu, rows [dim A, 2 dim A) give log sigma
    (clamped to [log_std_min, log_std_max]). ``forward`` / ``pre_activation`` / ``squash`` keep the
    Actor meaning for the deterministic policy sc_a tanh(mu), so code written for DDPG's actor
    (evaluation, dead-unit reports) sees the policy Algorithm 4.1 evaluates.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        hidden: Sequence[int] = (100, 100),
        action_scale: float = 1.0,
        log_std_min: float = -20.0,
        log_std_max: float = 2.0,
    ):
        nn.Module.__init__(self)
        self.obs_dim, self.action_dim, self.action_scale = int(obs_dim), int(action_dim), float(action_scale)
        self.log_std_min, self.log_std_max = float(log_std_min), float(log_std_max)
        self._build(self.obs_dim, 0, 2 * self.action_dim, hidden)

    def mean_log_std(self, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mu_theta(s), log sigma_theta(s)) from the one head ``l3``."""
        head = self._output(self._hidden(s))
        mean, log_std = head[..., : self.action_dim], head[..., self.action_dim :]
        return mean, torch.clamp(log_std, self.log_std_min, self.log_std_max)

    def pre_activation(self, s: torch.Tensor) -> torch.Tensor:
        """mu_theta(s): the deterministic policy is sc_a tanh(mu)."""
        return self.mean_log_std(s)[0]

    def sample(self, s: torch.Tensor, eps: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The reparameterised a = sc_a tanh(mu + sigma eps) and its log pi(a|s) (Eq. A.2)."""
        mean, log_std = self.mean_log_std(s)
        u = mean + torch.exp(log_std) * eps
        return self.squash(u), squashed_gaussian_log_prob(u, mean, log_std, self.action_scale)

    def sliced(self, keep1: Sequence[int], keep2: Sequence[int]) -> SquashedGaussianActor:
        """A dense actor with only units ``keep1`` of layer 1 and ``keep2`` of layer 2 (Eq. 4.11)."""
        small = SquashedGaussianActor(
            self.obs_dim,
            self.action_dim,
            (len(keep1), len(keep2)),
            self.action_scale,
            self.log_std_min,
            self.log_std_max,
        )
        self._sliced_into(small, keep1, keep2)
        return small


# ---------------------------------------------------------------------- the agent
class SAC(ActorCriticAgent):
    """Actor, twin critics and their targets, three Adam optimisers (actor, critics, alpha), replay.

    The same interface as :class:`~trikaya_lite.agents.DDPG` (``for_env``, ``act``,
    ``frozen_policy``, ``explore``, ``store``, ``ready``, ``update``, ``state_dict``, ``rng_state``,
    ``spec``, ...), so the training loop, checkpoints and the pruning pipeline take either.
    ``critic`` / ``critic2`` are Q_phi_1 / Q_phi_2; ``critics`` lists both (pruning treats them alike).
    ``noise`` is the N(0, I) source of the reparameterisation eps, for acting and for the updates;
    ``seed`` fixes it, the initialisation and the replay sampling (three streams, as DDPG).

    Shared with the other algorithm (:class:`~trikaya_lite.agents.actor_critic.ActorCriticAgent`):
    ``for_env``, ``normalize`` (Algorithm 4.1, line 4), ``store``, ``ready``, ``polyak_update``
    (Eq. 3.10) and ``rng_state``/``set_rng_state``.
    """

    NETWORKS = ("actor", "critic", "critic2", "critic_target", "critic2_target")
    ALGO = "sac"

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        obs_low,
        obs_high,
        config: SACConfig | None = None,
        seed: int = 0,
        action_scale: float = 1.0,
    ):
        self.config = cfg = config if config is not None else SACConfig()
        if not isinstance(cfg, SACConfig):
            raise ValueError(f"SAC needs a SACConfig, got {type(cfg).__name__}")
        self.obs_dim, self.action_dim, self.seed = int(obs_dim), int(action_dim), int(seed)
        self.action_scale = float(action_scale)
        self.obs_low, self.obs_high = check_bounds(obs_low, obs_high, self.obs_dim)
        self.target_entropy = float(-self.action_dim if cfg.target_entropy is None else cfg.target_entropy)
        init_seed, replay_seed, noise_seed = np.random.SeedSequence(self.seed).spawn(3)
        self._centre = torch.as_tensor((self.obs_high + self.obs_low) / 2, dtype=torch.float32)
        self._half_range = torch.as_tensor((self.obs_high - self.obs_low) / 2, dtype=torch.float32)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(init_seed.generate_state(1)[0]))
            actor = SquashedGaussianActor(
                obs_dim, action_dim, cfg.hidden, action_scale, cfg.log_std_min, cfg.log_std_max
            )
            critic = Critic(obs_dim, action_dim, cfg.critic_sizes, cfg.critic_action_layer)
            critic2 = Critic(obs_dim, action_dim, cfg.critic_sizes, cfg.critic_action_layer)
        # log alpha is the learned variable, so alpha = exp(log alpha) stays positive
        self.log_alpha = torch.tensor(math.log(cfg.alpha), dtype=torch.float32, requires_grad=cfg.learn_alpha)
        self.alpha_optim = torch.optim.Adam([self.log_alpha], lr=cfg.alpha_lr) if cfg.learn_alpha else None
        self.set_networks(actor, critic, critic2)
        self.replay = ReplayBuffer(cfg.replay_capacity, obs_dim, action_dim, seed=replay_seed)
        self.noise = GaussianNoise(action_dim, 1.0, seed=noise_seed)
        self.updates = 0
        self.last_losses: dict[str, torch.Tensor | float] = {}

    def set_networks(
        self,
        actor: SquashedGaussianActor,
        critic: Critic,
        critic2: Critic,
        critic_target: Critic | None = None,
        critic2_target: Critic | None = None,
    ) -> None:
        """Install (new) networks, e.g. a sliced ticket: targets default to copies, Adam starts fresh.

        The temperature and its optimiser are kept.
        """
        cfg = self.config
        self.actor, self.critic, self.critic2 = actor, critic, critic2
        self.critic_target = (copy.deepcopy(critic) if critic_target is None else critic_target).requires_grad_(False)
        self.critic2_target = (copy.deepcopy(critic2) if critic2_target is None else critic2_target).requires_grad_(
            False
        )
        self.actor_optim = torch.optim.Adam(actor.parameters(), lr=cfg.actor_lr, fused=True)
        self.critic_optim = torch.optim.Adam(
            [*critic.parameters(), *critic2.parameters()], lr=cfg.critic_lr, fused=True
        )
        self._actor_params = list(actor.parameters())
        targets = [*self.critic_target.parameters(), *self.critic2_target.parameters()]
        self._polyak_pairs = (targets, [*critic.parameters(), *critic2.parameters()])

    @property
    def critics(self) -> tuple[Critic, Critic]:
        """(Q_phi_1, Q_phi_2): what ``prune_critic`` prunes, each with its own row scores."""
        return self.critic, self.critic2

    def enforce_masks(self) -> None:
        """Mask hygiene after a prune (Algorithm 4.4 lines 20-21), for SAC's five networks.

        What :func:`trikaya_lite.pruning.enforce_masks` does for DDPG: each critic target takes its
        critic's masks, every network is re-projected (Eq. 3.58), Adam restarts and re-projects the
        online networks after every step. (SAC has no target actor.)
        """
        from ..pruning import apply_masks

        for online, target in ((self.critic, self.critic_target), (self.critic2, self.critic2_target)):
            target.set_row_masks(online.mask1, online.mask2)
        for name in self.NETWORKS:
            apply_masks(getattr(self, name))
        self.set_networks(self.actor, self.critic, self.critic2, self.critic_target, self.critic2_target)
        self.actor_optim.register_step_post_hook(lambda *_: apply_masks(self.actor))
        self.critic_optim.register_step_post_hook(lambda *_: (apply_masks(self.critic), apply_masks(self.critic2)))

    def spec(self) -> dict:
        """Everything needed to rebuild this agent (JSON-able); ``algo`` tells it from a DDPG spec."""
        return {
            "algo": self.ALGO,
            "obs_dim": self.obs_dim,
            "action_dim": self.action_dim,
            "obs_low": self.obs_low.tolist(),
            "obs_high": self.obs_high.tolist(),
            "config": self.config.to_dict(),
            "seed": self.seed,
            "action_scale": self.action_scale,
        }

    @classmethod
    def from_spec(cls, spec: dict) -> SAC:
        if spec.get("algo") != cls.ALGO:
            raise ValueError(f"not a SAC agent spec (algo {spec.get('algo')!r})")
        return cls(
            spec["obs_dim"],
            spec["action_dim"],
            spec["obs_low"],
            spec["obs_high"],
            SACConfig.from_dict(spec["config"]),
            spec["seed"],
            spec["action_scale"],
        )

    # ------------------------------------------------------------------ acting
    @property
    def alpha(self) -> float:
        """The entropy temperature alpha of Eqs. A.1-A.5."""
        return float(torch.exp(self.log_alpha.detach()))

    def act(self, obs) -> np.ndarray:
        """The deterministic evaluation policy alpha = sc_a tanh(mu_theta(s))."""
        obs = self._check_obs(obs)
        with torch.inference_mode():
            return self.actor(self.normalize(torch.from_numpy(obs))).numpy().astype(np.float64)

    def frozen_policy(self):
        """A numpy copy of the deterministic policy sc_a tanh(mu_theta(s)) (Eq. 4.10 with the mean rows of l3)."""
        a, k = self.actor, self.action_dim
        W = [layer.weight.detach().numpy() for layer in (a.l1, a.l2, a.l3)]
        b = [layer.bias.detach().numpy() for layer in (a.l1, a.l2, a.l3)]
        return numpy_policy(
            W[:2] + [W[2][:k]],
            b[:2] + [b[2][:k]],
            a.mask1.numpy(),
            a.mask2.numpy(),
            self._centre.numpy(),
            self._half_range.numpy(),
            a.action_scale,
        )

    def explore(self, obs) -> np.ndarray:
        """Behaviour action a ~ pi_theta(.|s) (Eq. A.2), with eps from ``noise``."""
        obs = self._check_obs(obs)
        eps = torch.from_numpy(self.noise().astype(np.float32))
        with torch.inference_mode():
            action, _ = self.actor.sample(self.normalize(torch.from_numpy(obs)), eps)
        return np.clip(action.numpy().astype(np.float64), -self.action_scale, self.action_scale)

    def entropy(self, observations, rng: np.random.Generator) -> float:
        """The entropy metric E = -mean_i log pi(a_i|s_i), a_i ~ pi(.|s_i) drawn with ``rng`` (Section 5.1.3).

        ``observations`` are raw states (n, obs_dim), e.g. those an evaluation visited; this is
        MushroomRL's ``SACPolicy.entropy(states)``, a one-sample Monte Carlo estimate per state.
        """
        obs = np.asarray(observations, dtype=np.float32)
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim or len(obs) == 0 or not np.isfinite(obs).all():
            raise ValueError(
                f"observations must be a non-empty finite (n, {self.obs_dim}) array, got shape {obs.shape}"
            )
        eps = torch.from_numpy(rng.standard_normal((len(obs), self.action_dim), dtype=np.float32))
        with torch.inference_mode():
            _, log_prob = self.actor.sample(self.normalize(torch.from_numpy(obs)), eps)
        return float(-log_prob.mean())

    # ------------------------------------------------------------------ learning
    def sample_eps(self, n: int) -> torch.Tensor:
        """n draws of eps ~ N(0, I) for the reparameterisation, from the agent's own generator."""
        return torch.from_numpy(self.noise.rng.standard_normal((n, self.action_dim), dtype=np.float32))

    def soft_bellman_target(self, reward, next_obs_n, terminated, eps: torch.Tensor | None = None) -> torch.Tensor:
        """y = r + gamma (1 - terminated) (min_i Q_phi'_i(s_k, a_k) - alpha log pi(a_k|s_k)) (Eq. A.4).

        a_k = sc_a tanh(mu + sigma eps) ~ pi_theta(.|s_k) with the current actor (SAC has no target
        actor); clipped double-Q: the smaller of the two target critics. ``next_obs_n`` is normalised.
        """
        eps = self.sample_eps(len(next_obs_n)) if eps is None else eps
        with torch.no_grad():
            next_action, next_log_prob = self.actor.sample(next_obs_n, eps)
            next_q = torch.minimum(
                self.critic_target(next_obs_n, next_action), self.critic2_target(next_obs_n, next_action)
            )
            return reward + self.config.gamma * (1.0 - terminated) * (next_q - self.alpha * next_log_prob)

    def critic_loss(self, obs_n, action, target) -> torch.Tensor:
        """L(phi_1) + L(phi_2), each mean (Q_phi_i(s, a) - y)^2 against the target of Eq. A.4."""
        return torch.mean((self.critic(obs_n, action) - target) ** 2) + torch.mean(
            (self.critic2(obs_n, action) - target) ** 2
        )

    def actor_loss(self, obs_n, eps: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """L_actor(theta) = mean(alpha log pi(a|s) - min_i Q_phi_i(s, a)), a reparameterised (Eq. A.5).

        Returns the loss and log pi(a|s) (for the temperature step).
        """
        eps = self.sample_eps(len(obs_n)) if eps is None else eps
        action, log_prob = self.actor.sample(obs_n, eps)
        q = torch.minimum(self.critic(obs_n, action), self.critic2(obs_n, action))
        return torch.mean(self.alpha * log_prob - q), log_prob

    def temperature_loss(self, log_prob: torch.Tensor) -> torch.Tensor:
        """L(alpha) = -mean(alpha (log pi(a|s) + H_target)) (Haarnoja et al. 2018b, Eq. 18).

        Its gradient raises alpha while the policy's entropy -log pi is below H_target and lowers
        it above, so the entropy term of Eq. A.1 holds the entropy near the target.
        """
        return -torch.mean(torch.exp(self.log_alpha) * (log_prob.detach() + self.target_entropy))

    def update(self, batch: dict[str, torch.Tensor] | None = None) -> None:
        """One SAC update on a minibatch from D: both critics, then actor and temperature, then targets.

        Critic step on Eq. A.4's target; actor step on Eq. A.5 following the fresh critics; a
        temperature step (when learned); the Polyak step of Eq. 3.10 on both target critics. During
        the first ``actor_delay`` updates only the critics learn.
        """
        batch = self.replay.sample(self.config.batch_size) if batch is None else batch
        obs_n, next_obs_n = self.normalize(batch["obs"]), self.normalize(batch["next_obs"])
        losses = {
            "critic": self.update_critics(obs_n, batch["action"], batch["reward"], next_obs_n, batch["terminated"])
        }
        if self.updates >= self.config.actor_delay:
            losses["actor"], log_prob = self.update_actor(obs_n)
            if self.alpha_optim is not None:
                losses["alpha"] = self.update_temperature(log_prob)
        self.polyak_update()
        self.updates += 1
        self.last_losses = losses

    def update_critics(self, obs_n, action, reward, next_obs_n, terminated) -> torch.Tensor:
        """One Adam step on L(phi_1) + L(phi_2) with the target of Eq. A.4; returns the loss before the step."""
        return self.optimize(
            self.critic_optim, self.critic_loss(obs_n, action, self.soft_bellman_target(reward, next_obs_n, terminated))
        )

    def update_actor(self, obs_n) -> tuple[torch.Tensor, torch.Tensor]:
        """One Adam step on L_actor (Eq. A.5), actor parameters only; returns the loss and log pi."""
        loss, log_prob = self.actor_loss(obs_n)
        self.optimize_actor_parameters(loss)
        return loss.detach(), log_prob.detach()

    def update_temperature(self, log_prob: torch.Tensor) -> torch.Tensor:
        """One Adam step of log alpha on the temperature loss; returns the loss before the step."""
        return self.optimize(self.alpha_optim, self.temperature_loss(log_prob))

    # ------------------------------------------------------------------ state
    def state_dict(self, optimizers: bool = True) -> dict:
        """Network, temperature (and optionally optimiser) state as tensors: ``torch.load(weights_only=True)``."""
        state = {name: getattr(self, name).state_dict() for name in self.NETWORKS}
        state["log_alpha"] = self.log_alpha.detach().clone()
        state["updates"] = self.updates
        if optimizers:
            state["actor_optim"] = self.actor_optim.state_dict()
            state["critic_optim"] = self.critic_optim.state_dict()
            if self.alpha_optim is not None:
                state["alpha_optim"] = self.alpha_optim.state_dict()
        return state

    def load_state_dict(self, state: dict) -> None:
        """Load :meth:`state_dict` output; a different architecture raises a ValueError naming the shapes."""
        for name in (*self.NETWORKS, "log_alpha"):
            if name not in state:
                raise ValueError(f"checkpoint has no {name!r} state (keys: {sorted(state)})")
        for name in self.NETWORKS:
            check_shapes(name, state[name], getattr(self, name).state_dict())
        for name in self.NETWORKS:
            getattr(self, name).load_state_dict(state[name])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        if "actor_optim" in state:
            self.actor_optim.load_state_dict(state["actor_optim"])
            self.critic_optim.load_state_dict(state["critic_optim"])
            if self.alpha_optim is not None:
                self.alpha_optim.load_state_dict(state["alpha_optim"])
        self.updates = int(state.get("updates", 0))

    def parameters_finite(self) -> bool:
        return bool(torch.isfinite(self.log_alpha).all()) and all(
            torch.isfinite(p).all() for name in self.NETWORKS for p in getattr(self, name).parameters()
        )
