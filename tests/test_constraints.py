"""ConstraintSet: CasADi derivatives against finite differences, and clear errors."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from trikaya_lite.constraints import ConstraintSet
from trikaya_lite.tasks.circular_track import circular_track_constraints


def sphere_with_planes() -> ConstraintSet:
    """A made-up 3-D set: the unit sphere, two planes and one curved inequality."""
    q = ca.SX.sym("q", 3)
    x, y, z = q[0], q[1], q[2]
    return ConstraintSet(q, f=[x**2 + y**2 + z**2 - 1], g=[z - 0.6, -x - 0.7, x**2 * y - 0.5 * z**3 - 0.4])


def numeric_f_g(cs: ConstraintSet, q: np.ndarray) -> np.ndarray:
    f, g = cs.values(q)
    return np.concatenate((f, g))


def finite_difference_jacobian(fun, q, h=1e-6):
    columns = [(fun(q + h * e) - fun(q - h * e)) / (2 * h) for e in np.eye(len(q))]
    return np.stack(columns, axis=1)


def check_derivatives(cs: ConstraintSet, q: np.ndarray, dq: np.ndarray) -> None:
    values = cs.evaluate(q, dq)
    J = np.vstack((values.J_f, values.J_g))
    np.testing.assert_allclose(J, finite_difference_jacobian(lambda p: numeric_f_g(cs, p), q), atol=1e-6)
    # b = d/dt (J(q) q_dot) q_dot along q(t) = q + t q_dot: a directional derivative of J q_dot
    h = 1e-6

    def J_times_dq(t):
        shifted = cs.evaluate(q + t * dq, dq)
        return np.vstack((shifted.J_f, shifted.J_g)) @ dq

    b_numeric = (J_times_dq(h) - J_times_dq(-h)) / (2 * h)
    np.testing.assert_allclose(np.concatenate((values.b_f, values.b_g)), b_numeric, atol=1e-5)
    np.testing.assert_allclose(np.concatenate((values.f, values.g)), numeric_f_g(cs, q), atol=1e-12)


coordinates = st.floats(-2.0, 2.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(q=arrays(np.float64, 2, elements=coordinates), dq=arrays(np.float64, 2, elements=coordinates))
def test_circle_derivatives_match_finite_differences(q, dq):
    check_derivatives(circular_track_constraints(), q, dq)


@settings(max_examples=60, deadline=None)
@given(q=arrays(np.float64, 3, elements=coordinates), dq=arrays(np.float64, 3, elements=coordinates))
def test_sphere_with_planes_derivatives_match_finite_differences(q, dq):
    check_derivatives(sphere_with_planes(), q, dq)


def test_circle_values_are_the_closed_forms_of_table_5_5():
    values = circular_track_constraints().evaluate([0.6, 0.8], [0.3, -0.4])
    np.testing.assert_allclose(values.J_f, [[1.2, 1.6]])
    np.testing.assert_allclose(values.J_g, [[0.0, -1.0]])
    np.testing.assert_allclose(values.b_f, [2 * (0.3**2 + 0.4**2)])  # J_dot q_dot = 2 |q_dot|^2
    np.testing.assert_allclose(values.b_g, [0.0])


def test_sizes_are_reported():
    cs = sphere_with_planes()
    assert (cs.n, cs.F, cs.G) == (3, 1, 3)
    assert cs.g_names == ["g1", "g2", "g3"]


def test_violation_is_max_of_abs_f_and_g():
    cs = circular_track_constraints()
    assert cs.violation([0.0, -0.9]) == pytest.approx(max(abs(0.81 - 1), 0.4))


def test_expression_depending_on_another_symbol_is_rejected():
    q, p = ca.SX.sym("q", 2), ca.SX.sym("p")
    with pytest.raises(ValueError, match=r"depend only on q.*\['p'\]"):
        ConstraintSet(q, f=[q[0] + p])


def test_too_many_equalities_are_rejected():
    q = ca.SX.sym("q", 2)
    with pytest.raises(ValueError, match="F=2 >= n=2"):
        ConstraintSet(q, f=[q[0], q[1]])


def test_q_must_be_pure_symbols():
    q = ca.SX.sym("q", 2)
    with pytest.raises(ValueError, match="pure CasADi SX symbols"):
        ConstraintSet(2 * q, f=[q[0]])


@pytest.mark.parametrize(
    "q, dq, message",
    [
        ([0.0, 1.0, 2.0], [0.0, 0.0], r"q must have shape \(2,\)"),
        ([0.0, 1.0], [0.0], r"dq must have shape \(2,\)"),
        ([np.nan, 1.0], [0.0, 0.0], "q must be finite"),
        ([0.0, 1.0], [np.inf, 0.0], "dq must be finite"),
    ],
)
def test_bad_inputs_raise_value_errors_naming_them(q, dq, message):
    with pytest.raises(ValueError, match=message):
        circular_track_constraints().evaluate(q, dq)


def test_a_set_without_constraints_of_one_kind_works():
    q = ca.SX.sym("q", 2)
    only_g = ConstraintSet(q, g=[q[0] - 1]).evaluate([0.5, 0.0], [1.0, 0.0])
    assert only_g.f.shape == (0,) and only_g.J_f.shape == (0, 2)
    np.testing.assert_allclose(only_g.g, [-0.5])


def test_rowwise_function_rows_are_the_single_calls_for_any_row_count():
    """The map is rebuilt per row count K and kept; each row is the single compiled call, bit for bit
    (the same generated code per row, so exact equality holds on every machine)."""
    from trikaya_lite.constraints import CompiledFunction, RowwiseFunction

    q = ca.SX.sym("q", 3)
    out = ca.vertcat(ca.sin(q[0]) * q[1] ** 2, ca.exp(q[2]) - q[0] * q[1])
    single, rows = CompiledFunction("f", q, out), RowwiseFunction("f", q, out)
    rng = np.random.default_rng(0)
    for K in (1, 6, 48, 6):
        x = rng.normal(size=(K, 3))
        result = rows(x)
        assert result.shape == (K, 2)
        for k in range(K):
            single.input[:] = x[k]
            assert np.array_equal(result[k], single())
