"""A DDPG update for small networks in numpy with analytic gradients and preallocated buffers.

In eager PyTorch a DDPG update of a [9, 9] ticket costs about as much as one of [100, 100]: the
time goes to dispatch, not to arithmetic. This module does the same update (Eqs. 3.10, 3.42-3.45:
critic step on the Bellman target, actor step through the freshly updated critic, Polyak
averaging; Adam as ``torch.optim.Adam``) with a few dozen numpy calls on float32 arrays that *are*
the torch parameters (``tensor.numpy()`` shares memory), so the cost follows the network's size.

Forward pass of both networks (Eq. 4.10), with row masks m1, m2:
    h1 = relu(W1 x1 + b1) m1,  h2 = relu(W2 x2 + b2) m2,  out = W3 h2 + b3
    actor: x1 = s, x2 = h1, alpha = sc_a tanh(out);  critic: x1 = s, x2 = [h1, alpha] (action at
    layer 2, the reference) or x1 = [s, alpha], x2 = h1 (action at layer 1); Q = out.
"""
from __future__ import annotations

import numpy as np
import torch

__all__ = ["NumpyDDPGUpdate", "adam_step", "numpy_policy", "single_threaded_blas", "stacked_policy"]

def single_threaded_blas() -> bool:
    """Run numpy's BLAS on one thread, as ``torch.set_num_threads(1)`` does for the torch path.

    At these matrix sizes a second BLAS thread only adds synchronisation, and on a loaded machine
    it costs 25x (17 ms instead of 0.66 ms per [100, 100] update, measured; docs/speed.md).
    Uses threadpoolctl; returns False when no BLAS pool was found to limit.
    """
    from threadpoolctl import threadpool_limits
    threadpool_limits(limits=1, user_api="blas")
    return any(info["user_api"] == "blas" for info in __import__("threadpoolctl").threadpool_info())


def adam_step(flat, grad, m, v, scratch, step: int, lr, beta1: float = 0.9, beta2: float = 0.999,
              eps: float = 1e-8) -> None:
    """``torch.optim.Adam``'s update, elementwise and in place on arrays of any shape (one seed or [K, P]).

    m <- b1 m + (1 - b1) g,  v <- b2 v + (1 - b2) g^2,
    flat <- flat - lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)      (torch's operation order)
    """
    bias1, bias2 = 1.0 - beta1 ** step, 1.0 - beta2 ** step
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

def numpy_policy(W: list, b: list, m1, m2, centre, half_range, scale):
    """A numpy copy of an actor's deterministic policy s -> sc_a tanh(W3 h2 + b3) (Eqs. 3.39 and 4.10).

    ``W``, ``b``: the three layers' float32 weights and biases (copied); m1, m2 the row masks;
    observations are min-max normalised with ``centre`` and ``half_range`` (Algorithm 4.1, line 4).
    The policy takes one observation [d] or a batch [B, d]; a batch is computed with one
    matrix-vector product per row (:func:`stacked_policy`), so row b is bit for bit the policy of
    obs[b] (one matrix product for the batch would round differently).
    """
    W, b = [np.array(w, dtype=np.float32) for w in W], [np.array(v, dtype=np.float32) for v in b]
    m1, m2 = np.array(m1, dtype=np.float32), np.array(m2, dtype=np.float32)
    centre, half_range, scale = np.array(centre), np.array(half_range), np.float32(scale)

    def policy(obs) -> np.ndarray:
        s = (np.asarray(obs, dtype=np.float32) - centre) / half_range
        if s.ndim == 2:
            return stacked_policy(s, W, b, m1, m2, scale)
        h1 = np.maximum(W[0] @ s + b[0], 0.0) * m1
        h2 = np.maximum(W[1] @ h1 + b[1], 0.0) * m2
        return (scale * np.tanh(W[2] @ h2 + b[2])).astype(np.float64)
    return policy


def stacked_policy(s: np.ndarray, W: list, b: list, m1, m2, scale) -> np.ndarray:
    """sc_a tanh(W3 h2 + b3) for R normalised observations s [R, d] -> [R, a] float64 (Eq. 4.10).

    One matrix-vector product per row, on stacks: weights [R, out, in] (one network per row, as in
    lockstep) or [out, in] (one network for all rows), biases and masks [R, out] or [out].
    """
    x = s[:, :, None]
    h1 = np.maximum(W[0] @ x + b[0][..., None], 0.0) * m1[..., None]
    h2 = np.maximum(W[1] @ h1 + b[1][..., None], 0.0) * m2[..., None]
    return (scale * np.tanh(W[2] @ h2 + b[2][..., None]))[:, :, 0].astype(np.float64)


class _Net:
    """numpy views on an Actor or Critic's parameters, plus gradient and Adam buffers."""

    def __init__(self, net, lr: float, kind: str):
        self.kind, self.action_dim = kind, net.action_dim
        self.action_layer = getattr(net, "action_layer", None)
        tensors = [net.l1.weight, net.l1.bias, net.l2.weight, net.l2.bias, net.l3.weight, net.l3.bias]
        # one contiguous buffer per network: the torch parameters become views of it, so Adam and
        # Polyak cost a handful of numpy calls whatever the number of layers
        self.flat = np.concatenate([t.detach().numpy().ravel() for t in tensors]).astype(np.float32)
        self.flat_grad = np.zeros_like(self.flat)
        self.tensors = tensors
        self.params, self.grads, offset = [], [], 0
        for t in tensors:
            size = t.numel()
            view = self.flat[offset:offset + size].reshape(t.shape)
            t.data = torch.from_numpy(view)
            self.params.append(view)
            self.grads.append(self.flat_grad[offset:offset + size].reshape(t.shape))
            offset += size
        self.m1, self.m2 = net.mask1.numpy(), net.mask2.numpy()
        self.scale = np.float32(getattr(net, "action_scale", 1.0))
        self.n1 = net.l1.out_features
        self.adam_m, self.adam_v = np.zeros_like(self.flat), np.zeros_like(self.flat)
        self._scratch = np.zeros_like(self.flat)
        self.lr, self.step = lr, 0

    def forward(self, x1: np.ndarray, alpha: np.ndarray | None = None):
        """Output and the intermediate values the backward pass needs."""
        W1, b1, W2, b2, W3, b3 = self.params
        if self.action_layer == 1:
            x1 = np.concatenate((x1, alpha), axis=1)
        z1 = x1 @ W1.T + b1
        h1 = np.maximum(z1, 0.0) * self.m1
        x2 = np.concatenate((h1, alpha), axis=1) if self.action_layer == 2 else h1
        z2 = x2 @ W2.T + b2
        h2 = np.maximum(z2, 0.0) * self.m2
        out = h2 @ W3.T + b3
        if self.kind == "actor":
            squashed = np.tanh(out)
            return self.scale * squashed, (x1, z1, x2, z2, h2, squashed, out)
        return out[:, 0], (x1, z1, x2, z2, h2, None, out)

    def backward(self, d_out: np.ndarray, cache, want_input_grad: bool = False,
                 penalty: float = 0.0, param_grads: bool = True) -> np.ndarray | None:
        """Gradients of sum(d_out * output) [+ penalty mean(u^2), u pre-tanh] into ``self.grads``.

        Optionally returns d/d alpha (critics); ``param_grads=False`` computes only that.
        """
        W1, _, W2, _, W3, _ = self.params
        x1, z1, x2, z2, h2, squashed, pre = cache
        if self.kind == "actor":
            d_out = d_out * self.scale * (1.0 - squashed * squashed)  # through sc_a tanh(u)
            if penalty:
                d_out = d_out + (2.0 * penalty / pre.size) * pre
        else:
            d_out = d_out[:, None]
        g = self.grads
        if param_grads:
            np.matmul(d_out.T, h2, out=g[4])
            g[5][:] = d_out.sum(0)
        dz2 = (d_out @ W3) * (z2 > 0) * self.m2
        if param_grads:
            np.matmul(dz2.T, x2, out=g[2])
            g[3][:] = dz2.sum(0)
        dx2 = dz2 @ W2
        if not param_grads and self.action_layer == 2:
            return dx2[:, self.n1:]
        dz1 = dx2[:, :self.n1] * (z1 > 0) * self.m1
        if param_grads:
            np.matmul(dz1.T, x1, out=g[0])
            g[1][:] = dz1.sum(0)
        if not want_input_grad:
            return None
        if self.action_layer == 2:
            return dx2[:, self.n1:]
        return (dz1 @ W1)[:, -self.action_dim:]  # x1 = [s, alpha]: the last columns

    def save_adam(self, optimizer: torch.optim.Optimizer) -> None:
        """Write the Adam moments and step count into ``optimizer`` (a torch Adam over these parameters).

        Its ``state_dict()`` is then what the torch path would save after the same steps; no
        state at all before the first step, as in torch.
        """
        params = self._check_optimizer(optimizer)
        optimizer.state.clear()
        if self.step == 0:
            return
        offset = 0
        for p in params:
            n = p.numel()
            optimizer.state[p] = {
                "step": torch.tensor(float(self.step), dtype=torch.float32),
                "exp_avg": torch.from_numpy(self.adam_m[offset:offset + n].reshape(p.shape).copy()),
                "exp_avg_sq": torch.from_numpy(self.adam_v[offset:offset + n].reshape(p.shape).copy())}
            offset += n

    def load_adam(self, optimizer: torch.optim.Optimizer) -> None:
        """Take the Adam moments and step count from ``optimizer`` (torch format, e.g. a checkpoint's)."""
        params = self._check_optimizer(optimizer)
        states = [optimizer.state.get(p) or {} for p in params]
        if not any(states):
            self.adam_m[:], self.adam_v[:], self.step = 0.0, 0.0, 0
            return
        steps = {float(st["step"]) for st in states if st}
        if len(steps) != 1 or not all(states):
            raise ValueError(f"Adam state must cover every {self.kind} parameter with one step count, "
                             f"got steps {sorted(steps)} for {sum(bool(st) for st in states)} of {len(params)}")
        offset = 0
        for p, st in zip(params, states):
            n = p.numel()
            self.adam_m[offset:offset + n] = st["exp_avg"].detach().reshape(-1).numpy()
            self.adam_v[offset:offset + n] = st["exp_avg_sq"].detach().reshape(-1).numpy()
            offset += n
        self.step = int(steps.pop())

    def _check_optimizer(self, optimizer) -> list:
        params = [p for group in optimizer.param_groups for p in group["params"]]
        if len(params) != len(self.tensors) or any(a is not b for a, b in zip(params, self.tensors)):
            raise ValueError(f"the optimizer does not hold this {self.kind}'s parameters in layer order")
        return params

    def adam(self, beta1: float = 0.9, beta2: float = 0.999, eps: float = 1e-8) -> None:
        """One ``torch.optim.Adam`` step (default betas, no weight decay) on the flat gradient."""
        self.step += 1
        adam_step(self.flat, self.flat_grad, self.adam_m, self.adam_v, self._scratch, self.step, self.lr,
                  beta1, beta2, eps)


class NumpyDDPGUpdate:
    """The update of :meth:`trikaya_lite.agents.DDPG.update` for an agent's networks, in numpy.

    Works in place on the agent's torch parameters, which become views of one contiguous numpy
    buffer per network (their values are unchanged); keeps its own Adam moments (starting from
    zero, as a freshly built agent or one just pruned). Use :meth:`update` with a batch from
    ``agent.replay``. ``DDPGConfig(update_backend='numpy')`` makes :meth:`DDPG.update` use it;
    :meth:`save_optimizer_state` / :meth:`load_optimizer_state` move the Adam state to and from
    the agent's torch optimisers, so checkpoints keep the torch format. Building it sets numpy's
    BLAS to one thread (:func:`single_threaded_blas`).
    """

    def __init__(self, agent):
        single_threaded_blas()
        cfg = agent.config
        self.gamma, self.tau = np.float32(cfg.gamma), np.float32(cfg.tau)
        self.penalty, self.actor_delay = float(cfg.preactivation_penalty), int(cfg.actor_delay)
        self.actor = _Net(agent.actor, cfg.actor_lr, "actor")
        self.critic = _Net(agent.critic, cfg.critic_lr, "critic")
        self.actor_target = _Net(agent.actor_target, 0.0, "actor")
        self.critic_target = _Net(agent.critic_target, 0.0, "critic")
        self.centre = agent._centre.numpy()
        self.half_range = agent._half_range.numpy()
        self.agent = agent

    def save_optimizer_state(self, actor_optim, critic_optim) -> None:
        """Adam moments and steps of actor and critic into the torch optimisers (for ``state_dict``)."""
        self.actor.save_adam(actor_optim)
        self.critic.save_adam(critic_optim)

    def load_optimizer_state(self, actor_optim, critic_optim) -> None:
        """Adam moments and steps of actor and critic from the torch optimisers (after ``load_state_dict``)."""
        self.actor.load_adam(actor_optim)
        self.critic.load_adam(critic_optim)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """P_minmax of Algorithm 4.1, line 4, as :meth:`DDPG.normalize`."""
        return (obs - self.centre) / self.half_range

    def update(self, batch: dict | None = None) -> dict[str, float]:
        """Critic step (Eqs. 3.44-3.45), actor step (Eqs. 3.42-3.43), Polyak step (Eq. 3.10)."""
        agent = self.agent
        if batch is None:
            idx = agent.replay.sample_indices(agent.config.batch_size)
            r = agent.replay
            batch = {"obs": r.obs[idx], "action": r.action[idx], "reward": r.reward[idx],
                     "next_obs": r.next_obs[idx], "terminated": r.terminated[idx]}
        batch = {k: v.numpy() if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
        s, s_next = self.normalize(batch["obs"]), self.normalize(batch["next_obs"])
        size = np.float32(s.shape[0])
        # critic: y = r + gamma (1 - d) Q'(s', pi'(s')), L = mean (Q(s, a) - y)^2
        next_alpha, _ = self.actor_target.forward(s_next)
        next_q, _ = self.critic_target.forward(s_next, next_alpha)
        y = batch["reward"] + self.gamma * (1.0 - batch["terminated"]) * next_q
        q, cache = self.critic.forward(s, batch["action"])
        critic_loss = float(np.mean((q - y) ** 2))
        self.critic.backward(2.0 * (q - y) / size, cache)
        self.critic.adam()
        losses = {"critic": critic_loss}
        if agent.updates >= self.actor_delay:  # the critic alone learns during the first actor_delay updates
            losses["actor"] = self.actor_step(s, size)
        # targets: theta' <- theta' + tau (theta - theta')
        for target, source in ((self.actor_target, self.actor), (self.critic_target, self.critic)):
            np.subtract(source.flat, target.flat, out=target._scratch)
            target._scratch *= self.tau
            target.flat += target._scratch
        agent.updates += 1
        return losses

    def actor_step(self, s: np.ndarray, size: np.float32) -> float:
        """L = -mean Q(s, pi(s)) [+ lambda mean u^2] through the updated critic; actor only (Eqs. 3.42-3.43)."""
        alpha, actor_cache = self.actor.forward(s)
        q_pi, critic_cache = self.critic.forward(s, alpha)
        # only d/d alpha is needed from the critic: its parameter gradients are not computed
        d_alpha = self.critic.backward(np.full_like(q_pi, -1.0 / size), critic_cache, want_input_grad=True,
                                       param_grads=False)
        self.actor.backward(d_alpha, actor_cache, penalty=self.penalty)
        self.actor.adam()
        pre = actor_cache[-1]
        return float(-np.mean(q_pi) + (self.penalty * np.mean(pre * pre) if self.penalty else 0.0))
