"""Constraint sets derived with CasADi (thesis Section 3.2.1, Eqs. 3.18 and 3.29-3.31).

A task writes its constraints once, as CasADi expressions of the configuration q:

    f(q) = 0   (F rows, F < n)        g(q) <= 0   (G rows)

and :class:`ConstraintSet` derives everything ATACOM needs from them: the Jacobians J_f, J_g
and the curvature terms b(q, q_dot) = J_dot q_dot = q_dot^T H q_dot (one Hessian form per row,
Eq. 3.31). The derivatives are compiled once into :class:`casadi.Function` objects and evaluated
through CasADi's copy-free buffer interface, so one call per control step costs well under a
microsecond plus the Python around it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np

from .metrics import step_violations

__all__ = ["ConstraintSet", "ConstraintValues", "CompiledFunction", "RowwiseFunction", "check_vector"]


def check_vector(name: str, value, size: int) -> np.ndarray:
    """Return ``value`` as a float64 vector of ``size`` entries, or raise a ValueError naming it."""
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {array.shape}: {value!r}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be finite, got {array}")
    return array


_NO_SPEEDS = np.zeros(0)  # violation() asks for c alone


def _as_column(name: str, expressions) -> ca.SX:
    if expressions is None:
        return ca.SX(0, 1)
    if isinstance(expressions, (list, tuple)):
        expressions = ca.vertcat(*expressions) if len(expressions) else ca.SX(0, 1)
    if isinstance(expressions, ca.MX):
        raise ValueError(f"{name} must be CasADi SX expressions (built from ca.SX.sym), got MX")
    expressions = ca.SX(expressions)
    if expressions.size2() != 1 and expressions.numel() > 0:
        if expressions.size1() == 1:
            expressions = expressions.T
        else:
            raise ValueError(f"{name} must be a column of expressions, got shape {expressions.shape}")
    return expressions


class CompiledFunction:
    """A CasADi function of one flat input vector with one flat output vector, called copy-free.

    ``input`` and ``output`` are numpy arrays bound to CasADi's buffer interface: write the
    input in place, call, read the output in place. This removes the ~15 µs of argument
    conversion of a plain ``Function.__call__``, which would dominate the per-step cost.

    With ``batch=K`` the function is CasADi's ``map`` over K states: ``input`` is [K, n_in] and
    ``output`` [K, n_out] (row k is state k; C order is CasADi's column-major layout of its
    (n, K) matrices), and each row is computed by the same code as the single call, bit for bit.
    """

    def __init__(self, name: str, inputs: ca.SX, outputs: ca.SX, batch: int | None = None):
        self.function = ca.Function(name, [inputs], [ca.densify(outputs)])
        evaluated = self.function
        if batch is None:
            self.input, self.output = np.zeros(inputs.numel()), np.zeros(outputs.numel())
        else:
            if isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch < 1:
                raise ValueError(f"batch must be a positive integer (the number of states), got {batch!r}")
            evaluated = self.function.map(int(batch))
            self.input, self.output = np.zeros((int(batch), inputs.numel())), np.zeros((int(batch), outputs.numel()))
        self._buffer, self._evaluate = evaluated.buffer()
        self._buffer.set_arg(0, memoryview(self.input))
        self._buffer.set_res(0, memoryview(self.output))

    def __call__(self) -> np.ndarray:
        self._evaluate()
        return self.output

    def at(self, *parts) -> np.ndarray:
        """Write ``parts`` one after another into ``input`` (along its last axis) and evaluate.

        ``f.at(q, dq)`` is f(q, q_dot) for an input [q; q_dot]. Returns the output buffer itself,
        overwritten by the next call: copy what must outlive it.
        """
        start = 0
        for part in parts:
            stop = start + np.shape(part)[-1]
            self.input[..., start:stop] = part
            start = stop
        if start != self.input.shape[-1]:
            raise ValueError(f"{self.function.name()} takes {self.input.shape[-1]} inputs, got {start}")
        self._evaluate()
        return self.output


class RowwiseFunction:
    """A CasADi function of one flat vector, evaluated on every row of a [K, n_in] array: [K, n_out].

    The map over K rows (:class:`CompiledFunction` with ``batch=K``) is built on the first call with
    K rows and kept, so any K may come; row k is, bit for bit, the single call at row k.
    """

    def __init__(self, name: str, inputs: ca.SX, outputs: ca.SX):
        self._symbols = (name, inputs, outputs)
        self._maps: dict[int, CompiledFunction] = {}

    def __call__(self, rows: np.ndarray) -> np.ndarray:
        K = rows.shape[0]
        f = self._maps.get(K)
        if f is None:
            f = self._maps[K] = CompiledFunction(*self._symbols, batch=K)
        f.input[:] = rows
        return f().copy()


@dataclass(frozen=True)
class ConstraintValues:
    """Everything a control step needs from the constraints at one state (q, q_dot)."""

    f: np.ndarray  # (F,)   equality values, f(q) = 0 on the manifold
    g: np.ndarray  # (G,)   inequality values, g(q) <= 0 when feasible
    J_f: np.ndarray  # (F, n) df/dq
    J_g: np.ndarray  # (G, n) dg/dq
    b_f: np.ndarray  # (F,)   q_dot^T H_f q_dot (Eq. 3.31)
    b_g: np.ndarray  # (G,)   q_dot^T H_g q_dot (Eq. 3.31)


class ConstraintSet:
    """Equality and inequality constraints of a task, with CasADi-derived derivatives (Eq. 3.18).

    Parameters
    ----------
    q : casadi.SX
        The configuration symbol, a column of n symbols (``ca.SX.sym("q", n)``).
    f : expressions of q, optional
        Equality constraints f(q) = 0 (F rows, 0 <= F < n).
    g : expressions of q, optional
        Inequality constraints g(q) <= 0 (G rows).
    f_names, g_names : names of the rows, used in ``info`` dictionaries and plots.
    """

    def __init__(
        self, q: ca.SX, f=None, g=None, f_names: Sequence[str] | None = None, g_names: Sequence[str] | None = None
    ):
        if not isinstance(q, ca.SX) or not q.is_valid_input() or q.size2() != 1:
            raise ValueError(f"q must be a column of pure CasADi SX symbols (ca.SX.sym('q', n)), got {q!r}")
        self.q = q
        self.n = q.numel()
        self.f_expr = _as_column("f", f)
        self.g_expr = _as_column("g", g)
        self.F = self.f_expr.numel()
        self.G = self.g_expr.numel()
        if self.F >= self.n:
            raise ValueError(f"need fewer equality constraints than coordinates: F={self.F} >= n={self.n}")
        self._check_depends_only_on_q("f", self.f_expr)
        self._check_depends_only_on_q("g", self.g_expr)
        self.f_names = list(f_names) if f_names is not None else [f"f{i + 1}" for i in range(self.F)]
        self.g_names = list(g_names) if g_names is not None else [f"g{i + 1}" for i in range(self.G)]
        if len(self.f_names) != self.F or len(self.g_names) != self.G:
            raise ValueError(
                f"got {len(self.f_names)} f_names for F={self.F} and {len(self.g_names)} g_names for G={self.G}"
            )

        self.dq = ca.SX.sym("dq", self.n)
        self.J_f_expr = ca.jacobian(self.f_expr, q)
        self.J_g_expr = ca.jacobian(self.g_expr, q)
        self.b_f_expr = self._curvature(self.J_f_expr)
        self.b_g_expr = self._curvature(self.J_g_expr)
        self._all = CompiledFunction(
            "constraint_values",
            ca.vertcat(q, self.dq),
            ca.vertcat(
                self.f_expr,
                self.g_expr,
                _row_major(self.J_f_expr),
                _row_major(self.J_g_expr),
                self.b_f_expr,
                self.b_g_expr,
            ),
        )
        self._values = CompiledFunction("constraint_f_g", q, ca.vertcat(self.f_expr, self.g_expr))
        self._values_rows = RowwiseFunction("constraint_f_g", self.q, ca.vertcat(self.f_expr, self.g_expr))

    def _check_depends_only_on_q(self, name: str, expression: ca.SX) -> None:
        allowed = {s.name() for s in ca.symvar(self.q)}
        foreign = sorted({s.name() for s in ca.symvar(expression)} - allowed)
        if foreign:
            raise ValueError(f"{name} may depend only on q, but it also depends on {foreign}")

    def _curvature(self, J: ca.SX) -> ca.SX:
        """b(q, q_dot) = d/dt(J(q)) q_dot = q_dot^T H(q) q_dot, one entry per row (Eq. 3.31)."""
        if J.numel() == 0:
            return ca.SX(0, 1)
        return ca.jtimes(ca.mtimes(J, self.dq), self.q, self.dq)

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, q, dq) -> ConstraintValues:
        """f, g, J_f, J_g, b_f, b_g at (q, q_dot) in one compiled call (copies, safe to keep)."""
        n, F, G = self.n, self.F, self.G
        self._all.input[:n] = check_vector("q", q, n)
        self._all.input[n:] = check_vector("dq", dq, n)
        out = self._all().copy()
        i = np.cumsum([F, G, F * n, G * n, F])
        return ConstraintValues(
            f=out[: i[0]],
            g=out[i[0] : i[1]],
            J_f=out[i[1] : i[2]].reshape(F, n),
            J_g=out[i[2] : i[3]].reshape(G, n),
            b_f=out[i[3] : i[4]],
            b_g=out[i[4] :],
        )

    def values(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(f(q), g(q)) only, e.g. for logging violations (copies)."""
        self._values.input[:] = check_vector("q", q, self.n)
        out = self._values().copy()
        return out[: self.F], out[self.F :]

    def violation(self, q) -> float:
        """max(|f(q)|, g(q)) over all rows: the per-step constraint violation c_i of Section 5.1.3."""
        f, g = self.values(q)
        return step_violations(f, g, _NO_SPEEDS, _NO_SPEEDS)[0]

    def values_batch(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(f, g) of K configurations q [K, n] at once: [K, F], [K, G] (copies; trusted input, the hot path)."""
        out = self._values_rows(q)
        return out[:, : self.F], out[:, self.F :]

    def viability_function(self, K_f, K_g, batch: int | None = None) -> "ViabilityFunction":
        """Compile c, J_c and psi of the viability constraints (Eqs. 3.28, 3.30, 3.31) for ATACOM.

        ``batch=K``: for K states at once (see :class:`ViabilityFunction`).
        """
        return ViabilityFunction(self, K_f, K_g, batch)


def _row_major(matrix: ca.SX) -> ca.SX:
    """Flatten a matrix row by row (CasADi's vec is column-major) so numpy can reshape it."""
    return ca.vec(matrix.T)


def _gain(name: str, value, size: int) -> np.ndarray:
    gain = np.broadcast_to(np.asarray(value, dtype=np.float64), (size,)).copy()
    if not (np.isfinite(gain).all() and (gain > 0).all()):
        raise ValueError(f"{name} must be strictly positive and finite, got {value!r}")
    return gain


class ViabilityFunction:
    """The viability constraint of Eq. 3.28 and its time derivative (Eqs. 3.29-3.31), compiled.

    Input  (q, q_dot, mu); output, in one call:
        c    = [f + K_f J_f q_dot ; g + K_g J_g q_dot + mu^2/2]       (Eq. 3.28)
        J_c  = [[K_f J_f, 0], [K_g J_g, diag(mu)]]                    (Eq. 3.30)
        psi  = [J_f q_dot + K_f b_f ; J_g q_dot + K_g b_g]            (Eq. 3.31)
    The arrays ``c``, ``J_c`` and ``psi`` are views on the output buffer, overwritten by each call.
    With ``batch=K`` it evaluates K states at once (CasADi ``map``): inputs [K, n], [K, n], [K, G];
    ``c`` [K, F+G], ``J_c`` [K, F+G, n+G], ``psi`` [K, F+G], row k bit for bit the single call's.
    """

    def __init__(self, constraints: ConstraintSet, K_f, K_g, batch: int | None = None):
        cs = constraints
        self.n, self.F, self.G = cs.n, cs.F, cs.G
        self.K_f = _gain("K_f", K_f, cs.F)
        self.K_g = _gain("K_g", K_g, cs.G)
        mu = ca.SX.sym("mu", cs.G)
        Kf, Kg = ca.diag(ca.DM(self.K_f)), ca.diag(ca.DM(self.K_g))
        dq = cs.dq
        c = ca.vertcat(cs.f_expr + Kf @ cs.J_f_expr @ dq, cs.g_expr + Kg @ cs.J_g_expr @ dq + 0.5 * mu**2)
        J_c = ca.blockcat(
            [[Kf @ cs.J_f_expr, ca.SX(cs.F, cs.G)], [Kg @ cs.J_g_expr, ca.diag(mu) if cs.G else ca.SX(0, 0)]]
        )
        psi = ca.vertcat(cs.J_f_expr @ dq + Kf @ cs.b_f_expr, cs.J_g_expr @ dq + Kg @ cs.b_g_expr)
        self._fn = CompiledFunction(
            "viability", ca.vertcat(cs.q, dq, mu), ca.vertcat(c, _row_major(J_c), psi), batch=batch
        )
        m, width = cs.F + cs.G, cs.n + cs.G
        out = self._fn.output
        self.c = out[..., :m]
        self.J_c = out[..., m : m + m * width].reshape(*out.shape[:-1], m, width)
        self.psi = out[..., m + m * width :]
        self._input = self._fn.input

    def __call__(self, q: np.ndarray, dq: np.ndarray, mu: np.ndarray) -> None:
        """Evaluate at (q, q_dot, mu); results land in ``self.c``, ``self.J_c``, ``self.psi``.

        Inputs are trusted here (the hot path); :class:`~trikaya_lite.atacom.Atacom` checks them.
        """
        n = self.n
        self._input[..., :n] = q
        self._input[..., n : 2 * n] = dq
        self._input[..., 2 * n :] = mu
        self._fn()
