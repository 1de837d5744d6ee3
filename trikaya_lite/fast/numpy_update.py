"""The DDPG update and the actor's forward pass in numpy, for K >= 1 agents of one shape at once.

In eager PyTorch a DDPG update of a [9, 9] ticket costs about as much as one of [100, 100]: the
time goes to dispatch, not to arithmetic. This module does the update of
:meth:`trikaya_lite.agents.DDPG.update` with analytic gradients on float32 arrays, so the cost
follows the network's size. It is the one numpy implementation of DDPG's equations:

    :meth:`NumpyDDPGUpdate.bellman_target`  y = r + gamma (1 - d) Q'(s', pi'(s'))           (Eq. 3.45)
    :meth:`NumpyDDPGUpdate.critic_step`     Adam step on mean (Q(s, a) - y)^2              (Eq. 3.44)
    :meth:`NumpyDDPGUpdate.actor_step`      Adam step on -mean Q(s, pi(s)) via the new critic (Eqs. 3.42-3.43)
    :meth:`NumpyDDPGUpdate.polyak_step`     theta' <- theta' + tau (theta - theta')          (Eq. 3.10)
    :func:`~trikaya_lite.agents.networks.actor_forward`  sc_a tanh(W3 h2 + b3) of Eq. 4.10, for acting
                                            (exploration, lockstep; evaluation's ``numpy_policy`` wraps it)

Adam is ``torch.optim.Adam``'s (:func:`adam_step`). The networks of K agents live in
:class:`StackedNetworks`: one [K, P] float32 buffer per network kind with layer views [K, out, in],
so every matrix product is ``np.matmul`` on a [K, ...] stack. With K = 1 (an agent accelerated by
:func:`trikaya_lite.fast.accelerate`) the agent's torch parameters *are* row 0 of that buffer
(``tensor.numpy()`` shares memory); with K > 1 (:mod:`trikaya_lite.experiment.lockstep`) the stacks are copies, written back
to the agents after each epoch. Seed k's arithmetic is the same whatever K, so a seed trained with
others is its plain run (bit for bit where BLAS takes the same kernel for each slice of a stack).

Forward pass of both networks (Eq. 4.10), with row masks m1, m2:
    h1 = relu(W1 x1 + b1) m1,  h2 = relu(W2 x2 + b2) m2,  out = W3 h2 + b3
    actor: x1 = s, x2 = h1, alpha = sc_a tanh(out);  critic: x1 = s, x2 = [h1, alpha] (action at
    layer 2, the reference) or x1 = [s, alpha], x2 = h1 (action at layer 1); Q = out.
"""

from __future__ import annotations

import numpy as np
import torch

from ..agents.networks import actor_forward, numpy_policy

__all__ = [
    "LAYERS",
    "NumpyDDPGUpdate",
    "StackedNetworks",
    "actor_forward",
    "adam_step",
    "adam_step_as_numpy_calls",
    "numpy_policy",
    "single_threaded_blas",
]

LAYERS = ("l1.weight", "l1.bias", "l2.weight", "l2.bias", "l3.weight", "l3.bias")
REPLAY_FIELDS = ("obs", "action", "reward", "next_obs", "terminated")
KERNELS = ("numpy", "compiled")  # the numpy calls below, or fast/compiled_update.py's numba loop


def single_threaded_blas() -> bool:
    """Run numpy's BLAS on one thread, as ``torch.set_num_threads(1)`` does for the torch path.

    At these matrix sizes a second BLAS thread only adds synchronisation, and on a loaded machine
    it costs 25x (17 ms instead of 0.66 ms per [100, 100] update, measured; docs/speed.md).
    Uses threadpoolctl; returns False when no BLAS pool was found to limit.
    """
    from threadpoolctl import threadpool_info, threadpool_limits

    threadpool_limits(limits=1, user_api="blas")
    return any(info["user_api"] == "blas" for info in threadpool_info())


def adam_step(
    flat, grad, m, v, step: int, lr: float, beta1: float = 0.9, beta2: float = 0.999, eps: float = 1e-8
) -> None:
    """``torch.optim.Adam``'s update, elementwise and in place on [K, P] float32 arrays (K networks).

    m <- b1 m + (1 - b1) g,  v <- b2 v + (1 - b2) g^2,
    flat <- flat - lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)      (torch's operation order)

    The bias corrections are computed here in Python; the elementwise pass is one compiled loop
    (:func:`~trikaya_lite.fast.compiled_update.adam_rows`), bit for bit the nine numpy calls of
    :func:`adam_step_as_numpy_calls` (float32 per operation; the 1 / sqrt(1 - b2^t) product in float64), at a
    fraction of their cost (docs/speed.md).
    """
    from .compiled_update import adam_rows

    bias1, bias2 = 1.0 - beta1**step, 1.0 - beta2**step
    f32 = np.float32
    adam_rows(
        flat,
        grad,
        m,
        v,
        f32(beta1),
        f32(beta2),
        f32(1.0 - beta1),
        f32(1.0 - beta2),
        1.0 / np.sqrt(bias2),
        f32(lr / bias1),
        f32(eps),
    )


def adam_step_as_numpy_calls(
    flat, grad, m, v, step: int, lr: float, beta1: float = 0.9, beta2: float = 0.999, eps: float = 1e-8
) -> None:
    """:func:`adam_step` as nine whole-array numpy calls: the specification of the compiled pass's rounding.

    tests/test_agents_fast.py checks the compiled pass against it bit for bit, and
    benchmarks/elementwise_passes.py times the two side by side.
    """
    scratch = np.empty_like(flat)
    bias1, bias2 = 1.0 - beta1**step, 1.0 - beta2**step
    m *= beta1
    m += (1.0 - beta1) * grad
    v *= beta2
    np.multiply(grad, grad, out=scratch)
    v += (1.0 - beta2) * scratch
    np.sqrt(v, out=scratch)
    scratch *= 1.0 / np.sqrt(bias2)
    scratch += eps
    np.divide(m, scratch, out=scratch)
    scratch *= lr / bias1
    flat -= scratch


# ---------------------------------------------------------------------------------------------- networks
def _layer(net, name: str) -> torch.Tensor:
    layer, kind = name.split(".")
    return getattr(getattr(net, layer), kind)


class StackedNetworks:
    """K Actors or K Critics of one shape as numpy stacks: one [K, P] buffer, layer views [K, out, in].

    ``share=True`` (K = 1 only) makes the torch parameters of ``nets[0]`` views of row 0, so an
    update here is an update of the torch network; otherwise the stacks are copies. Gradient and
    Adam buffers have the parameters' layout; ``lr`` is Adam's learning rate (0 for targets).
    ``buffer``, a float32 [K, P] view, receives the parameters (so that :class:`NumpyDDPGUpdate` can keep
    actor and critic side by side in one array and average both targets with one call).
    """

    def __init__(self, nets: list, kind: str, lr: float = 0.0, share: bool = False, buffer: np.ndarray | None = None):
        if share and len(nets) != 1:
            raise ValueError(f"only one network can share its parameters with the stack, got {len(nets)}")
        first = nets[0]
        self.kind, self.action_dim = kind, first.action_dim
        self.action_layer = getattr(first, "action_layer", None)
        self.scale = np.float32(getattr(first, "action_scale", 1.0))
        self.n1 = first.l1.out_features
        K = len(nets)
        values = np.stack(
            [np.concatenate([_layer(net, name).detach().numpy().ravel() for name in LAYERS]) for net in nets]
        ).astype(np.float32)
        if buffer is not None:
            if buffer.shape != values.shape or buffer.dtype != np.float32:
                raise ValueError(
                    f"the {kind} buffer must be float32 of shape {values.shape}, got {buffer.dtype} {buffer.shape}"
                )
            buffer[:] = values
        self.flat = values if buffer is None else buffer
        self.flat_grad = np.zeros_like(self.flat)
        self.tensors = [_layer(first, name) for name in LAYERS] if share else None
        self.params, self.grads, offset = [], [], 0
        for i, name in enumerate(LAYERS):
            shape = tuple(_layer(first, name).shape)
            size = int(np.prod(shape))
            self.params.append(self.flat[:, offset : offset + size].reshape(K, *shape))
            self.grads.append(self.flat_grad[:, offset : offset + size].reshape(K, *shape))
            if share:
                self.tensors[i].data = torch.from_numpy(self.params[i][0])
            offset += size
        if share:  # views of the torch buffers: masks set later (set_row_masks, a pruning round) count here too
            self.m1, self.m2 = first.mask1.numpy()[None, None, :], first.mask2.numpy()[None, None, :]
        else:
            self.m1 = np.stack([net.mask1.numpy() for net in nets])[:, None, :]
            self.m2 = np.stack([net.mask2.numpy() for net in nets])[:, None, :]
        self.adam_m, self.adam_v = np.zeros_like(self.flat), np.zeros_like(self.flat)
        self.lr, self.step = lr, 0
        # views made once (they follow the in-place updates): W^T [K, in, out], biases [K, 1, out]
        self._WT = [w.transpose(0, 2, 1) for w in self.params[0::2]]
        self._bias = [b[:, None, :] for b in self.params[1::2]]

    @property
    def size(self) -> int:
        return self.flat.shape[0]

    def forward(self, x1: np.ndarray, alpha: np.ndarray | None = None):
        """Output [K, B, a] (actor) or [K, B] (critic) and what the backward pass needs (Eq. 4.10)."""
        (W1T, W2T, W3T), (b1, b2, b3) = self._WT, self._bias
        if self.action_layer == 1:
            x1 = np.concatenate((x1, alpha), axis=2)
        z1 = x1 @ W1T
        z1 += b1
        h1 = np.maximum(z1, 0.0)
        h1 *= self.m1
        x2 = np.concatenate((h1, alpha), axis=2) if self.action_layer == 2 else h1
        z2 = x2 @ W2T
        z2 += b2
        h2 = np.maximum(z2, 0.0)
        h2 *= self.m2
        out = h2 @ W3T
        out += b3
        if self.kind == "actor":
            squashed = np.tanh(out)
            return self.scale * squashed, (x1, z1, x2, z2, h2, squashed, out)
        return out[:, :, 0], (x1, z1, x2, z2, h2, None, out)

    def backward(
        self, d_out: np.ndarray, cache, want_input_grad: bool = False, penalty: float = 0.0, param_grads: bool = True
    ) -> np.ndarray | None:
        """Gradients of sum(d_out * output) [+ penalty mean(u^2), u pre-tanh], per network, into ``grads``.

        Optionally returns d/d alpha (critics); ``param_grads=False`` computes only that.
        """
        W1, _, W2, _, W3, _ = self.params
        x1, z1, x2, z2, h2, squashed, pre = cache
        if self.kind == "actor":
            d_out = d_out * self.scale * (1.0 - squashed * squashed)  # through sc_a tanh(u)
            if penalty:
                d_out = d_out + (2.0 * penalty / pre[0].size) * pre
        else:
            d_out = d_out[:, :, None]
        g = self.grads
        if param_grads:
            np.matmul(d_out.transpose(0, 2, 1), h2, out=g[4])
            np.sum(d_out, axis=1, out=g[5])
        dz2 = d_out @ W3  # through relu and the mask: in place, no temporaries
        dz2 *= z2 > 0
        dz2 *= self.m2
        if param_grads:
            np.matmul(dz2.transpose(0, 2, 1), x2, out=g[2])
            np.sum(dz2, axis=1, out=g[3])
        dx2 = dz2 @ W2
        if not param_grads and self.action_layer == 2:
            return dx2[:, :, self.n1 :]
        dz1 = dx2[:, :, : self.n1] * (z1 > 0)
        dz1 *= self.m1
        if param_grads:
            np.matmul(dz1.transpose(0, 2, 1), x1, out=g[0])
            np.sum(dz1, axis=1, out=g[1])
        if not want_input_grad:
            return None
        if self.action_layer == 2:
            return dx2[:, :, self.n1 :]
        return (dz1 @ W1)[:, :, -self.action_dim :]  # x1 = [s, alpha]: the last columns

    def adam(self, beta1: float = 0.9, beta2: float = 0.999, eps: float = 1e-8) -> None:
        """One ``torch.optim.Adam`` step (default betas, no weight decay) per network, on the flat gradients."""
        self.step += 1
        adam_step(self.flat, self.flat_grad, self.adam_m, self.adam_v, self.step, self.lr, beta1, beta2, eps)

    # ------------------------------------------------------------------ Adam state in torch's format
    def load_adam(self, optimizers: list[dict], first: int = 0) -> None:
        """Adam moments and the step count from K ``torch.optim.Adam.state_dict()`` (no state: step 0).

        ``first``: the index of this network's first parameter in the optimiser (6 for TD3's Q_phi_2, whose
        parameters follow Q_phi_1's in one optimiser)."""
        steps = set()
        for k, state in enumerate(optimizers):
            entries = [state["state"].get(first + i) for i in range(len(LAYERS))]
            if not any(entries):
                self.adam_m[k], self.adam_v[k] = 0.0, 0.0
                steps.add(0)
                continue
            if not all(entries):
                raise ValueError(f"network #{k}: the Adam state covers only some {self.kind} parameters")
            steps.add(int(float(entries[0]["step"])))
            self.adam_m[k] = np.concatenate([e["exp_avg"].detach().reshape(-1).numpy() for e in entries])
            self.adam_v[k] = np.concatenate([e["exp_avg_sq"].detach().reshape(-1).numpy() for e in entries])
        if len(steps) != 1:
            raise ValueError(f"the {self.kind}s need one Adam step count, got {sorted(steps)}")
        self.step = steps.pop()

    def adam_state(self, k: int, template: dict, first: int = 0) -> dict:
        """Network k's Adam state in ``torch.optim.Adam.state_dict()`` format (``template``: its param_groups),
        its parameters numbered from ``first`` (as :meth:`load_adam`).

        No state at all before the first step, as in torch.
        """
        if self.step == 0:
            return {"state": {}, "param_groups": template["param_groups"]}
        state, offset = {}, 0
        for i, view in enumerate(self.params):
            n = view[k].size
            state[first + i] = {
                "step": torch.tensor(float(self.step), dtype=torch.float32),
                "exp_avg": torch.from_numpy(self.adam_m[k, offset : offset + n].reshape(view[k].shape).copy()),
                "exp_avg_sq": torch.from_numpy(self.adam_v[k, offset : offset + n].reshape(view[k].shape).copy()),
            }
            offset += n
        return {"state": state, "param_groups": template["param_groups"]}

    def network_state(self, k: int, template: dict) -> dict:
        """Network k's ``state_dict`` (masks from ``template``, the agent's own)."""
        return {**template, **{name: torch.from_numpy(view[k].copy()) for name, view in zip(LAYERS, self.params)}}


# ---------------------------------------------------------------------------------------------- the update
NETWORKS = ("actor", "critic", "actor_target", "critic_target")
TWIN_NETWORKS = (*NETWORKS, "critic2", "critic2_target")  # TD3's twin critic and its target


class NumpyDDPGUpdate:
    """DDPG's update (Algorithm 4.3, lines 20-24) for K >= 1 agents of one shape and one config.

    ``NumpyDDPGUpdate(agent)``: K = 1, working in place on the agent's torch parameters (which
    become views of the stacks, values unchanged), with its own Adam moments read from the
    agent's optimisers; :meth:`update` is the update of an agent accelerated with ``'numpy'``.
    ``NumpyDDPGUpdate([agent_1, ..., agent_K])``: copies of the K agents' networks and Adam
    states; :meth:`update_stacked` takes [K, B, ...] minibatches; :meth:`adam_state` and
    :meth:`network_state` give seed k's state back in torch format. Building it sets numpy's BLAS
    to one thread (:func:`single_threaded_blas`). ``kernel='compiled'`` runs :meth:`update_stacked`
    as one numba-compiled loop (:mod:`trikaya_lite.fast.compiled_update`): the same equations,
    a cost that follows the networks' size.
    """

    def __init__(self, agents, kernel: str = "numpy"):
        if kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
        self.kernel = kernel
        from .compiled_update import compile_elementwise, compile_kernel

        compile_elementwise()  # Adam's and Polyak's passes: compile (or load) now, never inside a timed epoch
        if kernel == "compiled":
            compile_kernel()
        single_threaded_blas()
        share = not isinstance(agents, (list, tuple))
        agents = [agents] if share else list(agents)
        first = agents[0]
        cfg = self.config = first.config
        if cfg.td3 and kernel != "numpy":
            raise ValueError(
                "TD3's options (twin_critics, target_noise, policy_delay) have the numpy update, not the compiled "
                f"kernel (kernel {kernel!r})"
            )
        self.agents = agents  # TD3's target noise: agent k's own target_rng, in place
        self.gamma, self.tau = np.float32(cfg.gamma), np.float32(cfg.tau)
        self.penalty, self.actor_delay = float(cfg.preactivation_penalty), int(cfg.actor_delay)
        self.policy_delay, self.twin = int(cfg.policy_delay), bool(cfg.twin_critics)
        self.target_noise, self.target_noise_clip = np.float32(cfg.target_noise), float(cfg.target_noise_clip)
        self.centre, self.half_range = first._centre.numpy(), first._half_range.numpy()
        lrs = {"actor": cfg.actor_lr, "critic": cfg.critic_lr, "critic2": cfg.critic_lr}
        # actor and critic (and TD3's Q_phi_2) side by side in one [K, P] array, the targets in another
        n_actor = sum(p.numel() for p in first.actor.parameters())
        n_total = n_actor + sum(p.numel() for p in first.critic.parameters())
        n_twin = n_total + (sum(p.numel() for p in first.critic2.parameters()) if self.twin else 0)
        self._online = np.empty((len(agents), n_twin), np.float32)
        self._targets = np.empty_like(self._online)
        buffers = {
            "actor": self._online[:, :n_actor],
            "critic": self._online[:, n_actor:n_total],
            "critic2": self._online[:, n_total:],
            "actor_target": self._targets[:, :n_actor],
            "critic_target": self._targets[:, n_actor:n_total],
            "critic2_target": self._targets[:, n_total:],
        }
        self.nets = {
            name: StackedNetworks(
                [getattr(a, name) for a in agents],
                "critic" if "critic" in name else "actor",
                lrs.get(name, 0.0),
                share,
                buffers[name],
            )
            for name in (TWIN_NETWORKS if self.twin else NETWORKS)
        }
        self.actor, self.critic = self.nets["actor"], self.nets["critic"]
        self.critic2, self.critic2_target = self.nets.get("critic2"), self.nets.get("critic2_target")
        # what the compiled kernel needs: (d, a, actor n1, n2, critic n1, n2, action layer), (gamma, tau, lrs, lambda, sc_a)
        self.shape = np.array(
            [
                first.actor.obs_dim,
                first.actor.action_dim,
                first.actor.l1.out_features,
                first.actor.l2.out_features,
                first.critic.l1.out_features,
                first.critic.l2.out_features,
                first.critic.action_layer,
            ],
            np.int64,
        )
        self.hyper = np.array([cfg.gamma, cfg.tau, cfg.critic_lr, cfg.actor_lr, self.penalty, self.actor.scale])
        self.actor_target, self.critic_target = self.nets["actor_target"], self.nets["critic_target"]
        if kernel == "compiled":  # what explore() hands the kernel: views, so they follow updates and masks
            from .compiled_update import explore_kernel

            self._explore_kernel, self._actor_masks = explore_kernel, (self.actor.m1[:, 0], self.actor.m2[:, 0])
        self.agent = first if share else None
        states = [
            (a.actor_optim.state_dict(), a.critic_optim.state_dict())
            if share
            else (lambda s: (s["actor_optim"], s["critic_optim"]))(a.state_dict())
            for a in agents
        ]
        self.load_optimizer_states([s[0] for s in states], [s[1] for s in states])

    @property
    def size(self) -> int:
        return self.actor.size

    def load_optimizer_states(self, actor_states: list[dict], critic_states: list[dict]) -> None:
        """Adam moments and steps from the K actor and K critic ``torch.optim.Adam.state_dict()`` (with TD3's
        twin critics the critic optimiser holds Q_phi_1's parameters, then Q_phi_2's)."""
        self.actor.load_adam(actor_states)
        self.critic.load_adam(critic_states)
        if self.twin:
            self.critic2.load_adam(critic_states, first=len(LAYERS))

    def optimizer_states(self, k: int, actor_template: dict, critic_template: dict) -> tuple[dict, dict]:
        """Agent k's actor and critic Adam ``state_dict()`` (templates: the agent's own, for param_groups)."""
        critic = self.critic.adam_state(k, critic_template)
        if self.twin:
            critic["state"].update(self.critic2.adam_state(k, critic_template, first=len(LAYERS))["state"])
        return self.actor.adam_state(k, actor_template), critic

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """P_minmax of Algorithm 4.1, line 4, as :meth:`DDPG.normalize`."""
        return (obs - self.centre) / self.half_range

    # ------------------------------------------------------------------ the steps, top to bottom
    def update(self, batch: dict | None = None) -> dict[str, float]:
        """K = 1: one update of the shared agent on ``batch`` ([B, ...]; None: drawn from its replay buffer)."""
        agent = self.agent
        if agent is None:
            raise ValueError(f"update() is the one-agent update; this one holds {self.size} agents: use update_stacked")
        if batch is None:
            replay = agent.replay
            idx = replay.sample_indices(self.config.batch_size)[None]  # [1, B]: the stack of one agent
            losses = self.update_indexed(
                {name: getattr(replay, name)[None] for name in REPLAY_FIELDS}, idx, agent.updates
            )[0]
        else:
            batch = {k: (v.numpy() if isinstance(v, torch.Tensor) else np.asarray(v))[None] for k, v in batch.items()}
            losses = self.update_stacked(batch, agent.updates)[0]
        agent.updates += 1
        return losses

    def update_indexed(self, sources: dict, idx: np.ndarray, updates: int) -> list[dict[str, float]]:
        """One update of each agent k on rows ``idx[k]`` [B] of its replay arrays ``sources[name][k]`` ([K, N, ...]).

        The compiled kernel gathers the rows itself; the numpy kernel gathers, then :meth:`update_stacked`.
        """
        if self.kernel == "compiled":
            from .compiled_update import update_compiled

            return update_compiled(self, sources, idx, updates)
        rows = np.arange(idx.shape[0])[:, None]
        return self.update_stacked({name: sources[name][rows, idx] for name in REPLAY_FIELDS}, updates)

    def update_stacked(self, batch: dict, updates: int) -> list[dict[str, float]]:
        """One update of each of the K agents on its minibatch (arrays [K, B, ...]) after ``updates`` updates.

        Critic step on Eq. 3.44 with the target of Eq. 3.45, actor step on Eq. 3.42 through the
        updated critic (gradient Eq. 3.43; not during the first ``actor_delay`` updates), Polyak
        step of Eq. 3.10. Returns each agent's losses.
        """
        if self.kernel == "compiled":  # the same steps as one compiled loop (compiled_update.py)
            K, B = batch["reward"].shape
            return self.update_indexed(
                {name: np.ascontiguousarray(batch[name], np.float32) for name in REPLAY_FIELDS},
                np.tile(np.arange(B), (K, 1)),
                updates,
            )
        s, s_next = self.normalize(batch["obs"]), self.normalize(batch["next_obs"])
        y = self.bellman_target(batch["reward"], s_next, batch["terminated"])
        critic_losses = self.critic_step(s, batch["action"], y)
        actor_losses = None
        if updates % self.policy_delay == 0:  # TD3's delayed actor and targets (policy_delay 1: every update)
            actor_losses = self.actor_step(s) if updates >= self.actor_delay else None
            self.polyak_step()
        if actor_losses is None:
            return [{"critic": float(c)} for c in critic_losses]
        return [{"critic": float(c), "actor": float(a)} for c, a in zip(critic_losses, actor_losses)]

    def bellman_target(self, reward, s_next, terminated) -> np.ndarray:
        """y = r + gamma (1 - terminated) Q_phi'(s', pi_theta'(s')) (Eqs. 3.12 and 3.45), [K, B].

        A terminated transition has no successor value; a truncated one (time limit) keeps it.
        ``s_next`` is normalised. TD3's options as :meth:`DDPG.bellman_target`: the target action smoothed with
        clipped noise from the agent's own ``target_rng`` (the same draws), the smaller of the two target critics.
        """
        next_alpha, _ = self.actor_target.forward(s_next)
        if self.target_noise:  # agent k's draws, as its one-agent update draws them
            eps = np.stack([a.target_rng.standard_normal(next_alpha.shape[1:], dtype=np.float32) for a in self.agents])
            eps = eps * self.target_noise
            eps = np.clip(eps, -self.target_noise_clip, self.target_noise_clip)
            next_alpha = np.clip(next_alpha + eps, -self.actor.scale, self.actor.scale)
        next_q, _ = self.critic_target.forward(s_next, next_alpha)
        if self.twin:
            next_q = np.minimum(next_q, self.critic2_target.forward(s_next, next_alpha)[0])
        return reward + self.gamma * (1.0 - terminated) * next_q

    def critic_step(self, s, action, y) -> np.ndarray:
        """One Adam step on L_critic(phi) = mean (Q_phi(s, alpha) - y)^2 (Eqs. 3.11 and 3.44); losses [K] before it.

        With TD3's twin critics both learn on the same y; the loss is the sum of theirs."""
        size = np.float32(s.shape[1])
        losses = 0.0
        for critic in (self.critic, self.critic2) if self.twin else (self.critic,):  # TD3: the sum of both losses
            q, cache = critic.forward(s, action)
            losses = losses + np.mean((q - y) ** 2, axis=1)
            critic.backward(2.0 * (q - y) / size, cache)
            critic.adam()
        return losses

    def actor_step(self, s) -> np.ndarray:
        """One Adam step on L_actor = -mean Q_phi(s, pi_theta(s)) [+ lambda mean z^2] (Eqs. 3.42-3.43); losses [K].

        The gradient (Eq. 3.43) flows through the freshly updated critic into the actor only: of
        the critic only d Q / d alpha is computed. z is the pre-tanh output of Eq. 4.10c; the
        penalty term is there only when ``preactivation_penalty`` lambda > 0 (not in the thesis).
        """
        size = np.float32(s.shape[1])
        alpha, actor_cache = self.actor.forward(s)
        q_pi, critic_cache = self.critic.forward(s, alpha)
        d_alpha = self.critic.backward(
            np.full_like(q_pi, -1.0 / size), critic_cache, want_input_grad=True, param_grads=False
        )
        self.actor.backward(d_alpha, actor_cache, penalty=self.penalty)
        self.actor.adam()
        q_mean = np.mean(q_pi, axis=1)
        if not self.penalty:
            return -q_mean
        pre = actor_cache[-1].reshape(self.size, -1)
        return -q_mean + self.penalty * np.mean(pre * pre, axis=1)

    def polyak_step(self) -> None:
        """phi' <- phi' + tau (phi - phi') and theta' likewise, for every agent (Eq. 3.10)."""
        from .compiled_update import polyak_rows

        polyak_rows(self._online, self._targets, self.tau)  # actor and critic in one array, the targets in another

    # ------------------------------------------------------------------ acting
    def policy_arrays(self, repeats: int = 1) -> tuple[list, list, np.ndarray, np.ndarray, np.float32]:
        """The actors' (W, b, m1, m2, sc_a) for :func:`actor_forward`, each agent's for ``repeats`` rows.

        Views of the live parameters when ``repeats == 1`` (they follow the updates), copies otherwise.
        """
        net = self.actor
        p = [np.repeat(q, repeats, axis=0) if repeats > 1 else q for q in net.params]
        m1, m2 = (np.repeat(m[:, 0], repeats, axis=0) for m in (net.m1, net.m2))
        return [p[0], p[2], p[4]], [p[1], p[3], p[5]], m1, m2, net.scale

    def explore(self, obs: np.ndarray, noise: np.ndarray, bound: float) -> np.ndarray:
        """Behaviour actions clip(pi_theta_k(s_k) + eps_k, -bound, bound) (Algorithm 4.3, line 9), one row per agent.

        ``obs`` [K, d] raw, ``noise`` [K, a]. The numpy kernel computes :meth:`policy`; the compiled one
        runs the same forward pass as one numba call (``compiled_update.explore_kernel``), which for a
        tiny actor costs a few microseconds instead of the numpy calls' tens.
        """
        if self.kernel == "compiled":
            noise = np.asarray(noise, dtype=np.float64)
            return self._explore_kernel(
                self._online,
                *self._actor_masks,
                np.asarray(obs, dtype=np.float32),
                noise,
                self.centre,
                self.half_range,
                self.shape,
                float(bound),
                np.empty(noise.shape),
            )
        return np.clip(self.policy(obs) + noise, -bound, bound)

    def policy(self, obs: np.ndarray, repeats: int = 1) -> np.ndarray:
        """alpha = pi_theta_k(s) for rows of observations (Eqs. 3.39, 4.10): agent k acts on rows k r ... k r + r - 1.

        ``obs`` [K r, d] raw; returns [K r, a] float64. With K = 1 and r = 1 a single observation
        [d] may be passed (as a row: the same arithmetic as lockstep's).
        """
        s = self.normalize(np.asarray(obs, dtype=np.float32))
        single = s.ndim == 1
        out = actor_forward(s[None] if single else s, *self.policy_arrays(repeats))
        return out[0] if single else out
