"""DDPG's update for K >= 1 agents as one compiled loop (numba): what a tiny ticket's update costs.

The numpy update (:mod:`trikaya_lite.fast.numpy_update`) makes about 150 numpy calls per update;
for a [1, 1] ... [9, 9] ticket each call does almost nothing, so the update costs the same ~300 us
whatever the network's size (docs/speed.md). Here the same update is one call into a function
compiled by numba: loops over the batch and the units, no temporaries beyond a few buffers, so the
cost follows the arithmetic. ``fast.accelerate(agent, 'compiled')`` (``update_backend='compiled'``)
selects it; everything around the update (the stacked parameter buffers shared with torch, Adam state
in torch's format, checkpoints, lockstep's stacks) is :class:`~trikaya_lite.fast.numpy_update.NumpyDDPGUpdate`'s.

The equations are those of the numpy update, step by step in :func:`ddpg_update_kernel`:

    y = r + gamma (1 - d) Q_phi'(s', pi_theta'(s'))                        (Eq. 3.45)
    Adam step on mean (Q_phi(s, alpha) - y)^2                              (Eq. 3.44)
    Adam step on -mean Q_phi(s, pi_theta(s)) via the updated critic      (Eqs. 3.42-3.43)
    theta' <- theta' + tau (theta - theta'), phi' likewise                 (Eq. 3.10)

with the forward pass of Eq. 4.10 (:func:`_forward`) and its analytic backward pass
(:func:`_backward`). Sums run over the batch in row order and over units in index order, in
float32 like the numpy update; only the summation order inside matrix products differs from BLAS's,
so the two agree to float32 rounding (~1e-7 relative per update), and each agrees with torch to
1e-6 (tests/test_agents_fast.py, tests/test_fast_training.py). A seed's arithmetic does not depend on K
or on the other agents, so lockstep with this backend is bit for bit the plain run on every machine.

The first call compiles the kernels (a few seconds); numba caches the machine code beside this
file (``cache=True``), so later processes load it in well under a second.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

__all__ = [
    "adam_elementwise",
    "adam_rows",
    "compile_elementwise",
    "compile_kernel",
    "ddpg_update_kernel",
    "explore_kernel",
    "polyak_rows",
    "update_compiled",
]


@njit(cache=True)
def _views(p, n_in1, n1, n_in2, n2, n_out):
    """The six layer views (W1, b1, W2, b2, W3, b3) of one network's flat parameters (torch's layout)."""
    o = 0
    W1 = p[o : o + n1 * n_in1].reshape(n1, n_in1)
    o += n1 * n_in1
    b1 = p[o : o + n1]
    o += n1
    W2 = p[o : o + n2 * n_in2].reshape(n2, n_in2)
    o += n2 * n_in2
    b2 = p[o : o + n2]
    o += n2
    W3 = p[o : o + n_out * n2].reshape(n_out, n2)
    o += n_out * n2
    return W1, b1, W2, b2, W3, p[o : o + n_out]


@njit(cache=True)
def _dense(x, W, b, out):
    """out = x W^T + b for a batch x [B, in] (one affine layer of Eq. 4.10).

    out[r, j] = b_j + x_r0 W_j0 + x_r1 W_j1 + ..., summed in that order; the loop runs over j
    innermost (on a transposed copy of W) so that the compiler can use vector instructions without
    reordering any sum.
    """
    n_out, n_in = W.shape
    WT = np.empty((n_in, n_out), np.float32)
    for j in range(n_out):
        for i in range(n_in):
            WT[i, j] = W[j, i]
    for r in range(x.shape[0]):
        row = out[r]
        for j in range(n_out):
            row[j] = b[j]
        for i in range(n_in):
            xi = x[r, i]
            for j in range(n_out):
                row[j] += xi * WT[i, j]


@njit(cache=True)
def _relu_masked(z, m, out, col0):
    """out[:, col0 + j] = relu(z[:, j]) m_j (Eq. 4.10's hidden layers with their row masks; NaN stays NaN)."""
    for r in range(z.shape[0]):
        for j in range(z.shape[1]):
            v = z[r, j]
            out[r, col0 + j] = (np.float32(0.0) if v < 0 else v) * m[j]


@njit(cache=True)
def _forward(p, x1, extra, m1, m2, n2, n_out, z1, x2, z2, h2, out):
    """Eq. 4.10 on a batch: h1 = relu(W1 x1 + b1) m1, x2 = [h1, extra], h2 = relu(W2 x2 + b2) m2, out = W3 h2 + b3.

    ``extra`` [B, e] joins the second layer's input (the action, for a critic with the action at
    layer 2; e = 0 otherwise). Fills the caches z1, x2, z2, h2 and ``out`` [B, n_out].
    """
    n1 = z1.shape[1]
    W1, b1, W2, b2, W3, b3 = _views(p, x1.shape[1], n1, x2.shape[1], n2, n_out)
    _dense(x1, W1, b1, z1)
    _relu_masked(z1, m1, x2, 0)
    for r in range(extra.shape[0]):
        for j in range(extra.shape[1]):
            x2[r, n1 + j] = extra[r, j]
    _dense(x2, W2, b2, z2)
    _relu_masked(z2, m2, h2, 0)
    _dense(h2, W3, b3, out)


@njit(cache=True)
def _policy(p, s, no_extra, m1, m2, n2, z1, x2, z2, h2, pre, squashed, alpha, scale):
    """alpha = sc_a tanh(W3 h2 + b3) of Eq. 4.10 on a batch; keeps the pre-activation and tanh for the backward pass."""
    _forward(p, s, no_extra, m1, m2, n2, alpha.shape[1], z1, x2, z2, h2, pre)
    for r in range(pre.shape[0]):
        for j in range(pre.shape[1]):
            squashed[r, j] = np.tanh(pre[r, j])
            alpha[r, j] = scale * squashed[r, j]


@njit(cache=True)
def _q_value(p, s_state, s_joint, action, action_layer, no_extra, m1, m2, n2, z1, x2, z2, h2, q):
    """Q_phi(s, alpha) of Eq. 4.10 on a batch: the action joins layer 1 (``s_joint`` = [s, alpha]) or layer 2."""
    if action_layer == 1:
        s_joint[:, s_state.shape[1] :] = action
        _forward(p, s_joint, no_extra, m1, m2, n2, 1, z1, x2, z2, h2, q)
    else:
        _forward(p, s_state, action, m1, m2, n2, 1, z1, x2, z2, h2, q)


@njit(cache=True)
def _dense_backward(dz, x, W, gW, gb, dx, param_grads, input_grad):
    """For one affine layer out = x W^T + b with upstream gradient dz [B, out]: gW += dz^T x and gb += the column
    sums of dz (``param_grads``), dx = dz W (``input_grad``); every sum runs over rows, then units, in order."""
    if input_grad:
        dx[:] = 0.0
    for r in range(dz.shape[0]):
        for j in range(W.shape[0]):
            d = dz[r, j]
            if param_grads:
                gb[j] += d
                for i in range(W.shape[1]):
                    gW[j, i] += d * x[r, i]
            if input_grad:
                for i in range(W.shape[1]):
                    dx[r, i] += d * W[j, i]


@njit(cache=True)
def _relu_backward(dh, z, m, dz):
    """dz = dh [:, :n] * (z > 0) * m: through relu(z) m (dh may be wider than z: its first columns are used)."""
    for r in range(z.shape[0]):
        for j in range(z.shape[1]):
            dz[r, j] = (dh[r, j] if z[r, j] > 0 else np.float32(0.0)) * m[j]


@njit(cache=True)
def _backward(p, g, x1, z1, x2, z2, h2, d_out, m1, m2, dx2, dx1, param_grads, input_grad):
    """The gradients of sum(d_out * out) for :func:`_forward`'s network, layer by layer from the output.

    ``param_grads``: into ``g`` (the flat gradient, the parameters' layout). ``input_grad``: also
    d/dx1 into ``dx1`` (needed when the action is in x1). d/dx2 is always left in ``dx2`` (its
    last columns are d/d extra).
    """
    B, n1, n2, n_out = x1.shape[0], z1.shape[1], z2.shape[1], d_out.shape[1]
    n_in1, n_in2 = x1.shape[1], x2.shape[1]
    W1, _, W2, _, W3, _ = _views(p, n_in1, n1, n_in2, n2, n_out)
    gW1, gb1, gW2, gb2, gW3, gb3 = _views(g, n_in1, n1, n_in2, n2, n_out)
    if param_grads:
        g[:] = 0.0
    dh2, dz2 = np.empty((B, n2), np.float32), np.empty((B, n2), np.float32)
    _dense_backward(d_out, h2, W3, gW3, gb3, dh2, param_grads, True)
    _relu_backward(dh2, z2, m2, dz2)
    _dense_backward(dz2, x2, W2, gW2, gb2, dx2, param_grads, True)
    if not (param_grads or input_grad):
        return
    dz1 = np.empty((B, n1), np.float32)
    _relu_backward(dx2, z1, m1, dz1)
    _dense_backward(dz1, x1, W1, gW1, gb1, dx1, param_grads, input_grad)


@njit(cache=True, error_model="numpy")
def adam_elementwise(p, g, m, v, b1, b2, c1, c2, inv_sqrt_bias2, step_size, eps):
    """``torch.optim.Adam``'s step (no weight decay) on one network's flat arrays, in place (1-D, one pass).

    m <- b1 m + c1 g,  v <- b2 v + c2 g^2,  p <- p - (m / (sqrt(v) inv_sqrt_bias2 + eps)) step_size,
    with c1 = 1 - b1, c2 = 1 - b2, inv_sqrt_bias2 = 1 / sqrt(1 - beta2^t), step_size = lr / (1 - beta1^t).
    Every operation rounds to float32 but the product with ``inv_sqrt_bias2`` (float64, then rounded),
    which is the sequence of numpy calls the numpy update made: bit for bit the same (no FMA: numba
    leaves multiplications and additions unfused without ``fastmath``). ``error_model='numpy'``: no
    ZeroDivisionError check (the denominator is >= eps > 0), so the loop vectorises.
    """
    for i in range(p.shape[0]):
        m[i] = b1 * m[i] + c1 * g[i]
        v[i] = b2 * v[i] + c2 * (g[i] * g[i])
        denom = np.float32(np.float32(np.sqrt(v[i])) * inv_sqrt_bias2) + eps
        p[i] -= (m[i] / denom) * step_size


@njit(cache=True)
def _adam(p, g, m, v, step, lr, beta1, beta2, eps):
    """``torch.optim.Adam``'s step at step number ``step``: :func:`adam_elementwise` with its factors.

    The bias corrections are computed here, in compiled code (numba's ``beta ** step`` can differ from
    Python's in the last bit: the numpy update computes them in Python).
    """
    bias1, bias2 = 1.0 - beta1**step, 1.0 - beta2**step
    adam_elementwise(
        p,
        g,
        m,
        v,
        np.float32(beta1),
        np.float32(beta2),
        np.float32(1.0 - beta1),
        np.float32(1.0 - beta2),
        1.0 / np.sqrt(bias2),
        np.float32(lr / bias1),
        np.float32(eps),
    )


@njit(cache=True, error_model="numpy")
def adam_rows(flat, grad, m, v, b1, b2, c1, c2, inv_sqrt_bias2, step_size, eps):
    """:func:`adam_elementwise` on each row of [K, P] arrays (K networks of one shape, one step number)."""
    for k in range(flat.shape[0]):
        adam_elementwise(flat[k], grad[k], m[k], v[k], b1, b2, c1, c2, inv_sqrt_bias2, step_size, eps)


@njit(cache=True)
def _polyak(online, targets, tau):
    """theta' <- theta' + tau (theta - theta') on one agent's flat parameters, in float32 (Eq. 3.10)."""
    for i in range(online.shape[0]):
        targets[i] += tau * (online[i] - targets[i])


@njit(cache=True)
def polyak_rows(online, targets, tau):
    """:func:`_polyak` on each row of [K, P] arrays (K agents), ``tau`` a float32."""
    for k in range(online.shape[0]):
        _polyak(online[k], targets[k], tau)


@njit(cache=True)
def _normalise(x, centre, half_range, out, col0):
    """out[:, col0:] = (x - centre) / half_range (P_minmax, Algorithm 4.1, line 4)."""
    for r in range(x.shape[0]):
        for i in range(x.shape[1]):
            out[r, col0 + i] = (x[r, i] - centre[i]) / half_range[i]


@njit(cache=True)
def ddpg_update_kernel(
    online,
    targets,
    actor_grad,
    critic_grad,
    actor_m,
    actor_v,
    critic_m,
    critic_v,
    actor_m1,
    actor_m2,
    critic_m1,
    critic_m2,
    obs_src,
    action_src,
    reward_src,
    next_obs_src,
    terminated_src,
    idx,
    centre,
    half_range,
    shape,
    critic_step,
    actor_step,
    hyper,
    losses,
):
    """One DDPG update of each of K agents (Algorithm 4.3, lines 20-24) on rows ``idx[k]`` of its replay.

    ``online`` / ``targets`` [K, P]: each agent's actor parameters then its critic's (flat, torch's
    layer order), updated in place with the Adam moments ``*_m``, ``*_v`` and gradient buffers
    ``*_grad``. Agent k's minibatch is rows ``idx[k]`` [B] of ``*_src[k]`` ([K, N, ...]: replay
    buffers, or a given batch with idx = 0 ... B-1). ``shape`` = (d, a, actor n1, n2, critic n1,
    n2, the critic's action layer). ``critic_step`` and ``actor_step`` are Adam's step numbers
    after this update (``actor_step`` 0: no actor step, the actor delay). ``hyper`` = (gamma, tau,
    critic lr, actor lr, penalty lambda, sc_a). ``losses`` [K, 2] receives the critic's and the
    actor's loss before their steps.
    """
    K, B = idx.shape[0], idx.shape[1]
    d, a, na1, na2, nc1, nc2 = shape[0], shape[1], shape[2], shape[3], shape[4], shape[5]
    critic_action_layer = shape[6]
    gamma, tau = np.float32(hyper[0]), np.float32(hyper[1])
    critic_lr, actor_lr, penalty, scale = hyper[2], hyper[3], hyper[4], hyper[5]
    obs, action = np.empty((B, d), np.float32), np.empty((B, a), np.float32)
    next_obs, reward, terminated = np.empty((B, d), np.float32), np.empty(B, np.float32), np.empty(B, np.float32)
    n_actor = actor_grad.shape[1]
    layer1 = critic_action_layer == 1
    cx1 = d + a if layer1 else d  # the critic's first and second layer inputs
    cx2 = nc1 if layer1 else nc1 + a
    s, s_next = np.empty((B, cx1), np.float32), np.empty((B, cx1), np.float32)  # the critic's x1 with layer 1
    s_actor, s_next_actor = np.empty((B, d), np.float32), np.empty((B, d), np.float32)
    az1, ax2, az2, ah2 = (
        np.empty((B, na1), np.float32),
        np.empty((B, na1), np.float32),
        np.empty((B, na2), np.float32),
        np.empty((B, na2), np.float32),
    )
    cz1, cx2_buf, cz2, ch2 = (
        np.empty((B, nc1), np.float32),
        np.empty((B, cx2), np.float32),
        np.empty((B, nc2), np.float32),
        np.empty((B, nc2), np.float32),
    )
    pre, squashed, alpha = np.empty((B, a), np.float32), np.empty((B, a), np.float32), np.empty((B, a), np.float32)
    q = np.empty((B, 1), np.float32)
    d_q, d_alpha_out = np.empty((B, 1), np.float32), np.empty((B, a), np.float32)
    dx2, dx1 = np.empty((B, cx2), np.float32), np.empty((B, cx1), np.float32)
    adx2 = np.empty((B, na1), np.float32)
    no_extra = np.empty((B, 0), np.float32)
    inv_b = np.float32(1.0 / B)
    sc = np.float32(scale)
    for k in range(K):
        actor_p, critic_p = online[k, :n_actor], online[k, n_actor:]
        actor_t, critic_t = targets[k, :n_actor], targets[k, n_actor:]
        for r in range(B):  # the minibatch
            row = idx[k, r]
            obs[r], action[r], next_obs[r] = obs_src[k, row], action_src[k, row], next_obs_src[k, row]
            reward[r], terminated[r] = reward_src[k, row], terminated_src[k, row]
        _normalise(obs, centre, half_range, s_actor, 0)  # contiguous copies: one compiled variant per function
        _normalise(next_obs, centre, half_range, s_next_actor, 0)
        if layer1:
            _normalise(obs, centre, half_range, s, 0)
            _normalise(next_obs, centre, half_range, s_next, 0)
        cm1, cm2 = critic_m1[k], critic_m2[k]
        # Eq. 3.45: y = r + gamma (1 - d) Q'(s', pi'(s'))
        _policy(
            actor_t, s_next_actor, no_extra, actor_m1[k], actor_m2[k], na2, az1, ax2, az2, ah2, pre, squashed, alpha, sc
        )
        _q_value(
            critic_t,
            s_next_actor,
            s_next,
            alpha,
            critic_action_layer,
            no_extra,
            cm1,
            cm2,
            nc2,
            cz1,
            cx2_buf,
            cz2,
            ch2,
            q,
        )
        y = np.empty(B, np.float32)
        for r in range(B):
            y[r] = reward[r] + gamma * (np.float32(1.0) - terminated[r]) * q[r, 0]
        # Eq. 3.44: one Adam step on mean (Q(s, alpha) - y)^2
        _q_value(critic_p, s_actor, s, action, critic_action_layer, no_extra, cm1, cm2, nc2, cz1, cx2_buf, cz2, ch2, q)
        loss = 0.0
        for r in range(B):
            diff = q[r, 0] - y[r]
            loss += diff * diff
            d_q[r, 0] = np.float32(2.0) * diff / np.float32(B)
        losses[k, 0] = loss / B
        _backward(
            critic_p,
            critic_grad[k],
            s if layer1 else s_actor,
            cz1,
            cx2_buf,
            cz2,
            ch2,
            d_q,
            cm1,
            cm2,
            dx2,
            dx1,
            True,
            False,
        )
        _adam(critic_p, critic_grad[k], critic_m[k], critic_v[k], critic_step, critic_lr, 0.9, 0.999, 1e-8)
        # Eqs. 3.42-3.43: one Adam step on -mean Q(s, pi(s)) through the updated critic
        if actor_step > 0:
            _policy(
                actor_p, s_actor, no_extra, actor_m1[k], actor_m2[k], na2, az1, ax2, az2, ah2, pre, squashed, alpha, sc
            )
            _q_value(
                critic_p, s_actor, s, alpha, critic_action_layer, no_extra, cm1, cm2, nc2, cz1, cx2_buf, cz2, ch2, q
            )
            q_sum, pre_sq = 0.0, 0.0
            for r in range(B):
                q_sum += q[r, 0]
                d_q[r, 0] = -inv_b
            _backward(
                critic_p,
                critic_grad[k],
                s if layer1 else s_actor,
                cz1,
                cx2_buf,
                cz2,
                ch2,
                d_q,
                cm1,
                cm2,
                dx2,
                dx1,
                False,
                layer1,
            )
            pen = np.float32(2.0 * penalty / (B * a))
            for r in range(B):
                for j in range(a):
                    t = squashed[r, j]  # through sc_a tanh(u)
                    g = dx1[r, d + j] if layer1 else dx2[r, nc1 + j]
                    d_alpha_out[r, j] = g * sc * (np.float32(1.0) - t * t)
                    if penalty:
                        d_alpha_out[r, j] += pen * pre[r, j]
                        pre_sq += pre[r, j] * pre[r, j]
            _backward(
                actor_p,
                actor_grad[k],
                s_actor,
                az1,
                ax2,
                az2,
                ah2,
                d_alpha_out,
                actor_m1[k],
                actor_m2[k],
                adx2,
                dx1,
                True,
                False,
            )
            _adam(actor_p, actor_grad[k], actor_m[k], actor_v[k], actor_step, actor_lr, 0.9, 0.999, 1e-8)
            losses[k, 1] = -q_sum / B + penalty * pre_sq / (B * a)
        # Eq. 3.10: the targets follow, every update
        _polyak(online[k], targets[k], tau)
    return losses


@njit(cache=True)
def explore_kernel(online, actor_m1, actor_m2, obs, noise, centre, half_range, shape, scale, out):
    """Behaviour actions clip(pi_theta_k(s_k) + eps_k, -sc_a, sc_a) of K agents (Algorithm 4.3, line 9).

    ``online`` [K, P] as in :func:`ddpg_update_kernel` (each actor's parameters first), ``obs`` [K, d]
    raw float32 (row k is agent k's observation), ``noise`` [K, a] float64 (eps_k, drawn by the
    caller), ``out`` [K, a] float64, ``scale`` sc_a (float64). pi is Eq. 4.10 after P_minmax
    (:func:`_normalise`, :func:`_policy`), computed in float32 like the update's forward pass; the
    sum with the noise and the clip are float64, as numpy's ``np.clip(policy + noise, -sc_a, sc_a)``.
    """
    K, d, a, na1, na2 = obs.shape[0], shape[0], shape[1], shape[2], shape[3]
    n_actor = d * na1 + na1 + na1 * na2 + na2 + na2 * a + a
    s = np.empty((1, d), np.float32)
    z1, x2 = np.empty((1, na1), np.float32), np.empty((1, na1), np.float32)
    z2, h2 = np.empty((1, na2), np.float32), np.empty((1, na2), np.float32)
    pre, squashed, alpha = np.empty((1, a), np.float32), np.empty((1, a), np.float32), np.empty((1, a), np.float32)
    no_extra = np.empty((1, 0), np.float32)
    sc = np.float32(scale)
    for k in range(K):
        _normalise(obs[k : k + 1], centre, half_range, s, 0)
        _policy(
            online[k, :n_actor], s, no_extra, actor_m1[k], actor_m2[k], na2, z1, x2, z2, h2, pre, squashed, alpha, sc
        )
        for j in range(a):
            v = np.float64(alpha[0, j]) + noise[k, j]
            out[k, j] = min(max(v, -scale), scale)
    return out


def compile_kernel() -> float:
    """Compile :func:`ddpg_update_kernel` now (or load it from numba's cache), once per process; the seconds taken.

    :class:`~trikaya_lite.fast.numpy_update.NumpyDDPGUpdate` calls it when it is built, so the
    compilation never lands inside a timed epoch. One call on a [1, 1] problem compiles the kernel
    for every size: the compiled code depends on the arrays' types, not their shapes.
    """
    if ddpg_update_kernel.signatures and explore_kernel.signatures:
        return 0.0
    start = time.perf_counter()
    K, B, N, d, a = 1, 2, 3, 1, 1
    n_actor, n_critic = 6, 7  # [1, 1] actor: 2 + 2 + 2 parameters; critic with the action at layer 2: 2 + 3 + 2
    f32 = np.float32
    ddpg_update_kernel(
        np.zeros((K, n_actor + n_critic), f32),
        np.zeros((K, n_actor + n_critic), f32),
        np.zeros((K, n_actor), f32),
        np.zeros((K, n_critic), f32),
        np.zeros((K, n_actor), f32),
        np.zeros((K, n_actor), f32),
        np.zeros((K, n_critic), f32),
        np.zeros((K, n_critic), f32),
        *(np.ones((K, 1), f32) for _ in range(4)),
        np.zeros((K, N, d), f32),
        np.zeros((K, N, a), f32),
        np.zeros((K, N), f32),
        np.zeros((K, N, d), f32),
        np.zeros((K, N), f32),
        np.zeros((K, B), np.int64),
        np.zeros(d, f32),
        np.ones(d, f32),
        np.array([d, a, 1, 1, 1, 1, 2], np.int64),
        1,
        1,
        np.array([0.99, 1e-3, 1e-3, 1e-3, 0.0, 1.0]),
        np.zeros((K, 2)),
    )
    explore_kernel(
        np.zeros((K, n_actor + n_critic), f32),
        np.ones((K, 1), f32),
        np.ones((K, 1), f32),
        np.zeros((K, d), f32),
        np.zeros((K, a)),
        np.zeros(d, f32),
        np.ones(d, f32),
        np.array([d, a, 1, 1, 1, 1, 2], np.int64),
        1.0,
        np.zeros((K, a)),
    )
    return time.perf_counter() - start


def compile_elementwise() -> None:
    """Compile (or load from numba's cache) :func:`adam_rows` and :func:`polyak_rows`, which the numpy update
    calls, for both layouts it passes: contiguous rows (one agent) and row views of a wider array (K agents)."""
    f32 = np.float32
    for wide in (np.zeros((1, 2), f32), np.zeros((2, 3), f32)):  # a [1, 2] slice is C-contiguous, a [2, 2] one not
        view = wide[:, :2]
        adam_rows(
            view,
            np.zeros((len(wide), 2), f32),
            np.zeros((len(wide), 2), f32),
            np.zeros((len(wide), 2), f32),
            f32(0.9),
            f32(0.999),
            f32(0.1),
            f32(0.001),
            1.0,
            f32(0.0),
            f32(1e-8),
        )
        polyak_rows(wide, np.zeros_like(wide), f32(0.0))


def update_compiled(update, sources: dict, idx: np.ndarray, updates: int) -> list[dict[str, float]]:
    """:meth:`NumpyDDPGUpdate.update_indexed` as one call of :func:`ddpg_update_kernel` (``update``: the NumpyDDPGUpdate).

    ``sources``: the five replay fields as [K, N, ...] float32 arrays; ``idx`` [K, B] the rows drawn.
    """
    actor, critic = update.actor, update.critic
    do_actor = updates >= update.actor_delay
    critic.step += 1
    if do_actor:
        actor.step += 1
    losses = np.zeros((update.size, 2), np.float64)
    ddpg_update_kernel(
        update._online,
        update._targets,
        actor.flat_grad,
        critic.flat_grad,
        actor.adam_m,
        actor.adam_v,
        critic.adam_m,
        critic.adam_v,
        actor.m1[:, 0],
        actor.m2[:, 0],
        critic.m1[:, 0],
        critic.m2[:, 0],
        sources["obs"],
        sources["action"],
        sources["reward"],
        sources["next_obs"],
        sources["terminated"],
        idx,
        update.centre,
        update.half_range,
        update.shape,
        critic.step,
        actor.step if do_actor else 0,
        update.hyper,
        losses,
    )
    if not do_actor:
        return [{"critic": float(c)} for c in losses[:, 0]]
    return [{"critic": float(c), "actor": float(x)} for c, x in losses]
