"""DDPG on the numpy or the compiled update: :func:`accelerate` attaches it to a reference agent.

:class:`~trikaya_lite.agents.DDPG` is the torch DDPG of Sections 3.1.4 and 3.2.3 (autograd and
``torch.optim.Adam``). :func:`accelerate` turns such an agent into a :class:`FastDDPG`: the same
agent, whose :meth:`~FastDDPG.update` and :meth:`~FastDDPG.explore` are
:class:`~trikaya_lite.fast.numpy_update.NumpyDDPGUpdate`'s (K = 1), working in place on the agent's
torch parameters. Everything else (losses, acting, checkpoints, the replay buffer, the noise) is
DDPG's own; checkpoints have the same format on every backend.

    'torch'     DDPG's own update (autograd + ``torch.optim.Adam``)
    'numpy'     analytic gradients on float32 arrays, the same Adam; agrees with 'torch' to ~1e-6
                per update and is much cheaper for small networks (:mod:`.numpy_update`)
    'compiled'  the numpy update's steps as one numba-compiled loop (:mod:`.compiled_update`): for
                tiny tickets several times cheaper still, for [100, 100] slower than numpy's BLAS
    'auto'      compiled for small networks, numpy for large ones (:func:`resolve_update_backend`,
                decided whenever networks are installed: a ticket installed into a Full-sized
                agent switches to the compiled loop)

The harness (:mod:`trikaya_lite.experiment`) accelerates every DDPG it builds by its config's
``update_backend``; a DDPG built by hand runs the torch update until :func:`accelerate` is called.
"""

from __future__ import annotations

from dataclasses import replace

from ..agents.actor_critic import UPDATE_BACKENDS
from ..agents.ddpg import DDPG
from .numpy_update import NumpyDDPGUpdate

__all__ = [
    "AUTO_COMPILED_WIDTH",
    "FastDDPG",
    "UPDATE_BACKENDS",
    "accelerate",
    "check_update_backend",
    "resolve_update_backend",
]

# 'auto' takes the compiled kernel when the actor or the critic is at most this wide (docs/speed.md: from [1, 1] to
# [9, 9] it is 5-7x cheaper than numpy's, and with a [100, 100] critic beside a small actor still cheaper), numpy's
# BLAS otherwise (Full [100, 100]: numpy 1.44 ms per update, compiled 1.60 ms)
AUTO_COMPILED_WIDTH = 32


def check_update_backend(backend: str) -> str:
    """``backend`` if it is one of :data:`UPDATE_BACKENDS`, else a ValueError naming the choices."""
    if backend not in UPDATE_BACKENDS:
        raise ValueError(f"update_backend must be one of {UPDATE_BACKENDS}, got {backend!r}")
    return backend


def resolve_update_backend(backend: str, actor_hidden, critic_hidden, td3: bool = False) -> str:
    """The update a config's ``update_backend`` selects for networks of these hidden sizes.

    'auto' is 'compiled' when the actor's or the critic's widest layer has at most
    ``AUTO_COMPILED_WIDTH`` units (a ticket, a random short network), else 'numpy' (Full, IMP's
    masked rounds: masks do not shrink the arrays); with TD3's options (``td3``, which the compiled
    kernel does not have) always 'numpy'. Every other value is itself.
    """
    if check_update_backend(backend) != "auto":
        return backend
    if td3:
        return "numpy"
    return "compiled" if min(max(actor_hidden), max(critic_hidden)) <= AUTO_COMPILED_WIDTH else "numpy"


def accelerate(agent, backend: str | None = None):
    """Give ``agent`` the update ``backend`` (default: its config's ``update_backend``); returns the agent.

    A DDPG becomes a :class:`FastDDPG` in place (its networks' parameters become views of the numpy
    update's buffers, values unchanged; its Adam state is read from its torch optimisers), or, with
    'torch', a plain DDPG again (the Adam state written back). A ``backend`` other than the config's
    is recorded in ``agent.config`` (a copy), so that checkpoints name the update that ran. Any other
    agent (SAC) has the torch update only and is returned unchanged for 'torch'.
    """
    backend = check_update_backend(agent.config.update_backend if backend is None else backend)
    if not isinstance(agent, DDPG):
        if backend != "torch":
            raise ValueError(
                f"{type(agent).__name__} has the torch update only; update_backend must be 'torch', "
                f"got {backend!r} (the numpy and compiled updates are DDPG's)"
            )
        return agent
    if isinstance(agent, FastDDPG):
        agent._detach()
    if backend != agent.config.update_backend:
        agent.config = replace(agent.config, update_backend=backend)
    if backend != "torch":
        agent.__class__ = FastDDPG
        agent._attach()
    return agent


class FastDDPG(DDPG):
    """:class:`~trikaya_lite.agents.DDPG` whose update and exploration run on the numpy update (K = 1).

    Built by :func:`accelerate`, never directly. :meth:`set_networks` (a sliced ticket, a pruning
    round's masks) rebuilds the numpy update on the new networks; the Adam state lives in the numpy
    update and is written into the torch optimisers whenever it is read (:meth:`state_dict`, a copy,
    a pickle), so a checkpoint or a copy is what the torch path would hold.
    """

    _numpy_update: NumpyDDPGUpdate

    @property
    def update_kernel(self) -> str:
        """The update this agent's networks get: 'numpy' or 'compiled' (``update_backend`` resolved)."""
        return resolve_update_backend(
            self.config.update_backend, self.actor.hidden, self.critic.hidden, self.config.td3
        )

    def _attach(self) -> None:
        """The numpy update (K = 1) on the current networks, its Adam state read from the torch optimisers."""
        self._numpy_update = NumpyDDPGUpdate(self, kernel=self.update_kernel)

    def _detach(self) -> None:
        """Back to a plain DDPG: the Adam state written into the torch optimisers, the numpy update dropped."""
        self._sync_optimizers()
        del self._numpy_update
        self.__class__ = DDPG

    def _sync_optimizers(self) -> None:
        """Write the numpy update's Adam moments and step counts into the torch optimisers' state."""
        actor, critic = self._numpy_update.optimizer_states(
            0, self.actor_optim.state_dict(), self.critic_optim.state_dict()
        )
        self.actor_optim.load_state_dict(actor)
        self.critic_optim.load_state_dict(critic)

    def set_networks(self, actor, critic, actor_target=None, critic_target=None, critic2=None, critic2_target=None):
        super().set_networks(actor, critic, actor_target, critic_target, critic2, critic2_target)
        self._attach()

    def __getstate__(self) -> dict:
        # copy.deepcopy and pickle: a copied tensor no longer shares the numpy buffer, so the numpy
        # update is rebuilt on the copy from the (synchronised) torch optimiser state
        self._sync_optimizers()
        return {key: value for key, value in self.__dict__.items() if key != "_numpy_update"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._attach()

    def explore(self, obs):
        """Behaviour action clip(pi(s_k) + eps_k) (Algorithm 4.3, line 9): :meth:`NumpyDDPGUpdate.explore`.

        The numpy forward pass of Eq. 4.10, or the compiled one, each equal to :meth:`act` to ~1e-6
        (float32 rounding) at a fraction of torch's per-call cost.
        """
        return self._numpy_update.explore(self._check_obs(obs)[None], self.noise()[None], self.action_scale)[0]

    def update(self, batch=None) -> None:
        """One DDPG update (Eqs. 3.10, 3.42-3.45) by :meth:`NumpyDDPGUpdate.update`, the order of :meth:`DDPG.update`."""
        delayed = self.updates % self.config.policy_delay  # TD3: no actor step; the log keeps its last loss
        losses = self._numpy_update.update(batch)
        if delayed and "actor" in self.last_losses:
            losses["actor"] = self.last_losses["actor"]
        self.last_losses = losses

    def state_dict(self, optimizers: bool = True) -> dict:
        if optimizers:
            self._sync_optimizers()
        return super().state_dict(optimizers)

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        if "actor_optim" in state:
            self._numpy_update.load_optimizer_states([self.actor_optim.state_dict()], [self.critic_optim.state_dict()])
