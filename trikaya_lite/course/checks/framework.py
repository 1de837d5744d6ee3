"""The grader framework: the ``checker`` decorator, calling and comparing, messages, hints, ``last_failure``.

Each ``check_*`` function takes the student's function, calls it on a few inputs and compares
with the package's reference (or with a property every correct answer has). It prints one line
when everything matches and raises ``AssertionError`` otherwise, with a hint: which input, what
was expected, what came back, and, for the usual mistakes, what probably went wrong. It never
shows the solution's code.

Conventions: arrays are numpy float arrays (CasADi ``DM``, torch tensors and lists are accepted
and converted), Jacobians have one row per constraint and one column per coordinate, vectors are
1-D. The checkers of notebooks 02 (DDPG) and 05 (pruning) pass torch tensors and networks and
import ``torch`` inside the checker, so that importing this module stays cheap.
"""

from __future__ import annotations

import functools
from typing import Callable, Iterable

import numpy as np

# The reference arithmetic of every comparison, bound when this module is executed (before any notebook code
# when ``grade`` runs it, :func:`trikaya_lite.course._grade_kernel.fresh_checks`): a notebook that rebinds
# ``np.allclose``, ``np.isclose`` or ``np.abs`` afterwards does not change what the checkers compare.
_asarray, _absolute, _isfinite, _argwhere = np.asarray, np.absolute, np.isfinite, np.argwhere
_array, _squeeze, _float = np.array, np.squeeze, float


def _isclose(got: np.ndarray, expected: np.ndarray, atol: float, rtol: float) -> np.ndarray:
    """Entry-wise |got - expected| <= atol + rtol |expected| (numpy's ``isclose`` rule, NaN never close)."""
    return _absolute(got - expected) <= atol + rtol * _absolute(expected)


def _allclose(got: np.ndarray, expected: np.ndarray, atol: float, rtol: float) -> bool:
    return bool(_isclose(got, expected, atol, rtol).all())


CHECKERS: dict[str, Callable] = {}
"""Every checker by name, with its ``title`` (used by the grade table and the tests)."""

Hint = tuple[Callable[[np.ndarray], bool], str]


def checker(title: str):
    """Register a checker under its function name, with a human title for the grade table."""

    def register(function):
        @functools.wraps(function)
        def wrapped(student_function, *args, **kwargs):
            if not callable(student_function):
                raise AssertionError(
                    f"{title}: pass your function itself (without calling it), "
                    f"got {type(student_function).__name__} {student_function!r}"
                )
            cases = function(student_function, *args, **kwargs)
            last_failure.clear()
            print(f"\u2714 {title}: passed ({cases} cases)")

        wrapped.title = title
        CHECKERS[function.__name__] = wrapped
        return wrapped

    return register


# ---------------------------------------------------------------------------------- machinery
def _is_tensor(value) -> bool:
    return type(value).__module__.startswith("torch") and hasattr(value, "detach")


def _is_network(value) -> bool:
    return hasattr(value, "parameters") and hasattr(value, "state_dict") and not _is_tensor(value)


def _fmt(value) -> str:
    if _is_tensor(value):
        value = value.detach().cpu().numpy()
    if _is_network(value):
        return _fmt_network(value)
    if isinstance(value, np.ndarray):
        if value.ndim >= 2 and value.size > 16:
            return f"<{'x'.join(map(str, value.shape))} array>"
        if value.dtype == bool:
            return np.array2string(value.astype(int), separator=" ", threshold=12)
        return np.array2string(value, precision=4, suppress_small=True, threshold=12, max_line_width=100)
    if isinstance(value, float):
        return f"{value:.6g}"
    return repr(value)


def _describe(name: str, args: dict) -> str:
    shown = ", ".join(f"{k}={_fmt(v)}" for k, v in args.items())
    call = f"{name}({shown})"
    if "array>" in shown:
        call += "\n  (the full inputs are in trikaya_lite.course.checks.last_failure['args'])"
    return call


last_failure: dict = {}
"""The inputs of the last failed case, to reproduce it: ``student_function(*last_failure["args"].values())``."""


def _call(student, name: str, args: dict):
    """Call the student's function positionally; turn every failure into a readable AssertionError."""
    last_failure.clear()
    last_failure.update(function=name, args=args)
    copies = [
        _array(v, copy=True) if isinstance(v, np.ndarray) else v.detach().clone() if _is_tensor(v) else v
        for v in args.values()
    ]
    try:
        return student(*copies)
    except NotImplementedError:
        raise AssertionError(
            f"{name} is not implemented yet (it still raises NotImplementedError): replace "
            f"that line with your code, run its cell, then this one again."
        ) from None
    except Exception as error:
        raise AssertionError(f"{_describe(name, args)} raised {type(error).__name__}: {error}") from error


def _as_array(value, call: str) -> np.ndarray:
    if _is_tensor(value):
        value = value.detach().cpu().numpy()
    try:
        array = _array(value, dtype=_float)  # also takes casadi.DM, lists and numpy scalars
    except (TypeError, ValueError):
        raise AssertionError(
            f"{call} returned {type(value).__name__} {value!r}, which is not an array of numbers"
        ) from None
    return array


def _expect(
    call: str,
    got,
    expected: np.ndarray,
    *,
    atol: float = 1e-8,
    rtol: float = 1e-6,
    vector: bool = False,
    hints: Iterable[Hint] = (),
) -> None:
    """Compare shapes, then values; on a mismatch say what came back and, if recognised, why.

    ``vector=True`` accepts a scalar for a one-entry vector (shape () for (1,)); matrices must have
    exactly the expected shape, so a transposed Jacobian is never accepted.
    """
    got = _as_array(got, call)
    expected = _asarray(expected, dtype=_float)
    if vector and got.size == expected.size and got.ndim != expected.ndim and _squeeze(got).ndim <= 1:
        got = got.reshape(expected.shape)
    if got.shape != expected.shape:
        message = f"{call}\n  expected an array of shape {expected.shape}, got shape {got.shape}: {_fmt(got)}"
        if got.ndim == 2 and got.shape == expected.shape[::-1]:
            message += (
                "\n  hint: it looks transposed. Rows are constraints (or outputs), columns are coordinates (or inputs)."
            )
        else:
            message += _first_hint(hints, got)
        raise AssertionError(message)
    if not _isfinite(got).all():
        raise AssertionError(f"{call}\n  expected {_fmt(expected)}\n  got      {_fmt(got)} (not finite)")
    if not _allclose(got, expected, atol, rtol):
        raise AssertionError(
            f"{call}\n  expected {_fmt(expected)}\n  got      {_fmt(got)}"
            + _difference(got, expected, atol, rtol)
            + _first_hint(hints, got)
        )


def _difference(got: np.ndarray, expected: np.ndarray, atol: float, rtol: float) -> str:
    """A line saying which entries differ and by how much (useful when no hint recognises the mistake)."""
    wrong = ~_isclose(got, expected, atol, rtol)
    gap = float(_absolute(got - expected).max())
    if expected.ndim == 0 or expected.size == 1:
        return f"\n  differs by {gap:.3g}"
    where = [
        str(tuple(int(i) for i in index)) if expected.ndim > 1 else str(int(index[0])) for index in _argwhere(wrong)[:4]
    ]
    more = ", ..." if wrong.sum() > 4 else ""
    return f"\n  differs at {int(wrong.sum())} of {wrong.size} entries ({', '.join(where)}{more}), by up to {gap:.3g}"


def _first_hint(hints: Iterable[Hint], got: np.ndarray) -> str:
    """The hint of the first known mistake that reproduces ``got``, or nothing."""
    for recognises, hint in hints:
        try:
            if recognises(got):
                return f"\n  hint: {hint}"
        except Exception:  # a recogniser that does not apply to this shape
            continue
    return ""


def _close(a, b, atol=1e-8, rtol=1e-6) -> bool:
    a, b = _asarray(a, _float), _asarray(b, _float)
    return a.shape == b.shape and _allclose(a, b, atol, rtol)


def _fmt_network(net) -> str:
    """A one-line description of an Actor or Critic (their parameters are not printed)."""
    hidden, name = getattr(net, "hidden", None), type(net).__name__
    if hidden is None:
        return f"<{name}>"
    if hasattr(net, "action_layer"):
        return (
            f"<{name}: state {net.obs_dim} + action {net.action_dim} (joins layer {net.action_layer}) "
            f"-> hidden {list(hidden)} -> Q>"
        )
    return f"<{name}: state {net.obs_dim} -> hidden {list(hidden)} -> action {net.action_dim}>"


def _numpy(tensor) -> np.ndarray:
    return tensor.detach().cpu().numpy().astype(float)


def _ddpg_case(
    seed: int,
    action_dim: int = 1,
    hidden=(8, 6),
    gamma: float = 0.99,
    critic_action_layer: int = 2,
    action_scale: float = 1.0,
    obs_dim: int = 4,
):
    """A small DDPG agent whose four networks all differ and whose outputs are of order 1.

    A fresh agent's targets are copies of its networks and its output layers are U(+-3e-3), which
    would hide most mistakes; every parameter is therefore moved by N(0, 0.3^2) noise.
    """
    import torch

    from ...agents import DDPG, DDPGConfig

    config = DDPGConfig(
        hidden=hidden, gamma=gamma, warmup=0, batch_size=8, replay_capacity=64, critic_action_layer=critic_action_layer
    )
    agent = DDPG(obs_dim, action_dim, -np.ones(obs_dim), np.ones(obs_dim), config, seed=seed, action_scale=action_scale)
    generator = torch.Generator().manual_seed(1000 + seed)
    with torch.no_grad():
        for net in (agent.actor, agent.critic, agent.actor_target, agent.critic_target):
            for parameter in net.parameters():
                parameter.add_(0.3 * torch.randn(parameter.shape, generator=generator))
    return agent
