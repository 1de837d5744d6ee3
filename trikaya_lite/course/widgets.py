"""Pure functions behind the course's sliders, and :func:`interact`, which puts sliders on them.

Every slider in a notebook is ``interact(plot_something, name=Slider(...))`` over a function here.
Each ``*_data`` function computes numbers from the slider values (unit-tested at defaults and
extremes); each ``plot_*`` function draws them into a new matplotlib ``Figure`` and returns it.

:func:`interact` builds the same widgets in test mode and in classroom mode, so nbval (which runs
the lectures through a kernel) executes the code a classroom run executes. It does not use
``ipywidgets.interact``: that captures the figure in an ``Output`` widget, and a headless client
(nbclient, under ``jupyter nbconvert --execute`` and nbval) has to mimic that widget: it registers
an output hook from the widget's state messages and sends every captured output back to the
kernel as a comm message while the cell runs. Headless runs of 04, 05 and 09 stalled at exactly
these cells (docs/course.md); nbclient issue 312 and nbconvert issue 2029 report the same intermittent
stall with ``interact``. With ``store_widget_state=False`` the mimic raises ``KeyError`` in
``nbclient/output_widget.py`` (it writes to widget state it never stored), reproducibly. Here the
first figure is a plain output, drawn while the cell runs (errors propagate, so a broken slider
fails the notebook), and a slider move replaces it through its display id
(``update_display_data``): no ``Output`` widget, no message from the client back to the kernel.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import traceback
from typing import Any, Callable

import numpy as np


__all__ = [
    "interact",
    "Interactive",
    "show",
    "discount_weights_data",
    "plot_discount_weights",
    "arm_jacobian_data",
    "plot_arm_jacobian",
    "error_correction_data",
    "plot_error_correction",
    "truncation_data",
    "plot_truncation",
    "csm_comparison_data",
    "plot_csm_comparison",
    "polyak_data",
    "plot_polyak",
    "sparsity_data",
    "plot_sparsity",
    "reversal_steps",
    "slack_sign_data",
    "plot_slack_sign",
]


# ---------------------------------------------------------------------------------- interact
def _default(function: Callable, name: str, control) -> Any:
    """The value a control starts at: a widget's value, else the function's default, else itself."""
    if hasattr(control, "value"):
        return control.value
    parameter = inspect.signature(function).parameters.get(name)
    if parameter is not None and parameter.default is not inspect.Parameter.empty:
        return parameter.default
    if isinstance(control, (list, tuple)) and control and not isinstance(control[0], (int, float)):
        return control[0]
    return control


def _png(figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=90)
    return buffer.getvalue()


def show(result) -> None:
    """Display a matplotlib ``Figure`` as a PNG (any backend, pyplot or not), below its label if it has one
    (a caption as text, which a reader can copy); other results as they are."""
    if result is None:
        return
    from IPython.display import Image, display
    from matplotlib.figure import Figure

    if isinstance(result, Figure):
        if result.get_label():
            print(result.get_label())
        display(Image(data=_png(result), format="png"))
    else:
        display(result)


def _rendered(result, printed: str) -> tuple[str, Any]:
    """(caption text, displayable) for what a plot function printed and returned."""
    from IPython.display import Image
    from matplotlib.figure import Figure

    if isinstance(result, Figure):
        label = result.get_label()
        return printed + (label + "\n" if label else ""), Image(data=_png(result), format="png")
    return printed, result


class Interactive:
    """What :func:`interact` returns: the controls (``widget``, a ``VBox``), the values drawn last
    (``values``), their caption (``text``: what the function printed, then the figure's label) and
    ``error`` (the traceback of the last failed redraw, or None)."""

    def __init__(self, function: Callable, controls: dict, fixed: dict):
        import ipywidgets

        self.function, self.controls, self.fixed = function, controls, fixed
        self.widget = ipywidgets.VBox(list(controls.values()))
        self.widget.add_class("widget-interact")  # the class ipywidgets.interact gives its box
        self.widget.add_class("trikaya-interact")
        self.values: dict = {}
        self.text, self.result, self.error = "", None, None
        self.draws = 0
        self._text_handle = self._figure_handle = None

    def current_values(self) -> dict:
        return {**{name: w.value for name, w in self.controls.items()}, **self.fixed}

    def _draw(self) -> tuple[str, Any]:
        values = self.current_values()
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            result = self.function(**values)
        self.values, self.draws = values, self.draws + 1
        self.text, self.result = _rendered(result, printed.getvalue())
        return self.text, self.result

    @staticmethod
    def _text(text: str) -> dict:
        return {"text/plain": text.rstrip("\n")}

    def display(self) -> None:
        """Show the controls, then the first drawing as plain outputs (errors propagate)."""
        from IPython.display import DisplayHandle, display

        display(self.widget)
        text, result = self._draw()
        self._text_handle, self._figure_handle = DisplayHandle(), DisplayHandle()
        self._text_handle.display(self._text(text), raw=True)
        if result is None:
            self._figure_handle.display(self._text(""), raw=True)
        else:
            self._figure_handle.display(result)
        for control in self.controls.values():
            control.observe(self.redraw, names="value")

    def redraw(self, change=None) -> None:
        """Draw at the controls' current values and replace the shown caption and figure (a slider moved).

        Runs from a widget callback, where nothing should raise: a failure shows its traceback instead."""
        try:
            text, result = self._draw()
            self.error = None
        except Exception:  # noqa: BLE001  (shown to the reader instead)
            self.error = traceback.format_exc()
            text, result = self.error, None
        if self._text_handle is not None:
            self._text_handle.update(self._text(text), raw=True)
            if result is None:
                self._figure_handle.update(self._text(""), raw=True)
            else:
                self._figure_handle.update(result)


def interact(function: Callable, **controls) -> Interactive:
    """Sliders over ``function`` (a ``plot_*`` function returning a ``Figure``), the same in every mode.

    ``controls`` are what ``ipywidgets.interact`` takes: widgets, ``ipywidgets.fixed`` values and
    abbreviations (a tuple for a slider, a list for a dropdown). The controls are displayed, the
    figure at their starting values is drawn at once as a plain output (so an executed copy shows
    it, and an error fails the cell), and moving a control redraws it in place through its display
    id. Nothing is captured by an ``Output`` widget (see the module docstring for why).
    """
    import ipywidgets

    widgets, fixed = {}, {}
    for name, control in controls.items():
        if isinstance(control, ipywidgets.fixed):
            fixed[name] = control.value
            continue
        widget = ipywidgets.interactive.widget_from_abbrev(control, _default(function, name, control))
        if widget is None:
            raise ValueError(f"{name}={control!r} cannot be turned into a control")
        if isinstance(widget, ipywidgets.fixed):
            fixed[name] = widget.value
            continue
        if not widget.description:
            widget.description = name
        widgets[name] = widget
    live = Interactive(function, widgets, fixed)
    live.display()
    return live


def _figure(ncols: int = 1, width: float = 5.0, height: float = 4.0):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * ncols, height), layout="constrained")
    axes = fig.subplots(1, ncols)
    return fig, axes


# ---------------------------------------------------------------------------------- 01: discounting
def discount_weights_data(gamma: float = 0.99, rate_hz: float = 250.0, duration: float = 4.0) -> dict:
    """The weights gamma^k of the rewards of one episode, against time, and the effective horizon.

    The effective horizon is 1 / (1 - gamma) steps, i.e. dt / (1 - gamma) seconds; the rewards
    within it carry 1 - gamma^H of the whole weight (about 63 % when H is large).
    """
    if not 0.0 < gamma < 1.0:
        raise ValueError(f"gamma must lie in (0, 1), got {gamma}")
    if rate_hz <= 0 or duration <= 0:
        raise ValueError(f"rate_hz and duration must be positive, got {rate_hz}, {duration}")
    dt = 1.0 / rate_hz
    steps = max(1, int(round(duration * rate_hz)))
    k = np.arange(steps)
    weights = gamma**k
    horizon_steps = 1.0 / (1.0 - gamma)
    within = k < horizon_steps
    return {
        "t": k * dt,
        "weights": weights,
        "dt": dt,
        "horizon_steps": horizon_steps,
        "horizon_seconds": horizon_steps * dt,
        "weight_within_horizon": float(weights[within].sum() / weights.sum()),
        "episode_weight": float(weights.sum()),
        "max_weight": horizon_steps,
    }


def plot_discount_weights(gamma: float = 0.99, rate_hz: float = 250.0, duration: float = 4.0):
    """gamma^k against time, with the effective horizon dt / (1 - gamma) shaded."""
    d = discount_weights_data(gamma, rate_hz, duration)
    fig, ax = _figure(width=7.0, height=3.2)
    ax.plot(
        d["t"], d["weights"], color="tab:blue", lw=2, label=r"weight $\gamma^k$ of the reward at time $k\,\Delta T$"
    )
    ax.axvspan(
        0.0,
        min(d["horizon_seconds"], d["t"][-1]),
        color="tab:orange",
        alpha=0.2,
        label=rf"effective horizon $\Delta T/(1-\gamma)$ = {d['horizon_seconds']:.3g} s",
    )
    ax.set_xlabel("time in the episode (s)")
    ax.set_ylabel("weight")
    ax.set_ylim(0, 1.05)
    ax.set_title(
        rf"$\gamma$ = {gamma:.4g} at {rate_hz:.4g} Hz: {100 * d['weight_within_horizon']:.0f} % of J's "
        f"weight lies in the first {d['horizon_seconds']:.3g} s of a {duration:.3g} s episode",
        fontsize=9,
    )
    ax.legend(loc="upper right", fontsize=8)
    return fig


# ---------------------------------------------------------------------------------- 03: the arm
def arm_jacobian_data(q1: float = 0.4, q2: float = 0.8, q3: float = -0.6) -> dict:
    """The planar arm's joints and the end-effector velocity each joint produces at unit speed.

    The columns of J(q) = d p_ee / d q are those velocities; the singular values of J give the
    velocity ellipse (radii) and tell how close the arm is to a singular configuration.
    """
    from .examples import finite_difference_jacobian, planar_arm_end_effector, planar_arm_points

    q = np.array([q1, q2, q3], dtype=float)
    J = finite_difference_jacobian(planar_arm_end_effector, q)
    U, s, _ = np.linalg.svd(J)
    return {"points": planar_arm_points(q), "J": J, "singular_values": s, "ellipse_axes": U * s}


def plot_arm_jacobian(q1: float = 0.4, q2: float = 0.8, q3: float = -0.6):
    """The arm, one arrow per Jacobian column, and the velocity ellipse J {||q_dot|| = 1}."""
    d = arm_jacobian_data(q1, q2, q3)
    fig, ax = _figure(width=5.0, height=5.0)
    p = d["points"]
    ax.plot(p[:, 0], p[:, 1], "-o", color="0.3", lw=4, ms=7, label="arm")
    ee = p[-1]
    colors = ("tab:red", "tab:green", "tab:purple")
    for i in range(3):
        ax.arrow(
            *ee, *(0.25 * d["J"][:, i]), width=0.008, color=colors[i], label=rf"$0.25\,\partial p/\partial q_{i + 1}$"
        )
    theta = np.linspace(0, 2 * np.pi, 100)
    ellipse = ee[:, None] + 0.25 * d["ellipse_axes"] @ np.stack((np.cos(theta), np.sin(theta)))
    ax.plot(*ellipse, "--", color="tab:blue", lw=1, label=r"$0.25\,J\dot q$, $\|\dot q\| = 1$")
    ax.set_aspect("equal")
    ax.set_xlim(-1.4, 1.4)
    ax.set_ylim(-1.4, 1.4)
    ax.grid(alpha=0.3)
    ax.set_title(f"singular values of J: {d['singular_values'][0]:.2f}, {d['singular_values'][1]:.2f}", fontsize=9)
    ax.legend(loc="lower left", fontsize=7)
    return fig


# ---------------------------------------------------------------------------------- 04: ATACOM
def error_correction_data(
    K_c: float = 100.0, alpha: float = 0.5, offset: float = 0.05, seconds: float = 2.0, basis: str = "svd"
) -> dict:
    """The Circular Track started ``offset`` off the circle, driven by a constant alpha.

    The task, the ATACOM controller (with this K_c) and the pymunk engine of the package, composed
    as ``ManifoldEnv`` composes them, but from a chosen start state: (0, 1 + offset) at rest.
    Returns the path q(t), |f(q)|, the viability residual |f + K_f J_f q_dot| of Eq. 3.26 (which
    the error correction drives to zero at the rate K_c; f then follows at the rate 1/K_f), g(q)
    and the largest joint speed.
    """
    from ..tasks.base import State, make_controller
    from ..tasks.circular_track import CircularTrack

    if K_c <= 0:
        raise ValueError(f"K_c must be positive, got {K_c}")
    task = CircularTrack(K_c=K_c)
    g = task.gains
    controller = make_controller(task, basis=basis)
    physics = task.make_physics("pymunk")
    state = State(q=np.array([0.0, 1.0 + offset]), dq=np.zeros(2))
    physics.reset(state)
    controller.reset(state.q, state.dq)
    steps = max(1, int(round(seconds / task.dt)))
    q, dq = np.zeros((steps + 1, 2)), np.zeros((steps + 1, 2))
    q[0], dq[0] = state.q, state.dq
    action = np.array([np.clip(alpha, -1.0, 1.0)])
    for k in range(steps):
        state = physics.step(controller.step(state.q, state.dq, action))
        q[k + 1], dq[k + 1] = state.q, state.dq
    values = [task.constraints.evaluate(x, v) for x, v in zip(q, dq)]
    f = np.array([v.f[0] for v in values])
    c_f = f + float(g.K_f) * np.array([v.J_f[0] @ x for v, x in zip(values, dq)])  # Eq. 3.26
    return {
        "t": np.arange(steps + 1) * task.dt,
        "q": q,
        "dq": dq,
        "abs_f": np.abs(f),
        "abs_c_f": np.abs(c_f),
        "g": np.array([v.g[0] for v in values]),
        "speed": np.abs(dq).max(axis=1),
        "K_c": K_c,
        "K_f": float(g.K_f),
        "dt": task.dt,
    }


def _draw_track(ax):
    theta = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(theta), np.sin(theta), color="tab:blue", lw=1.5, label="track f = 0")
    ax.axhline(-0.5, color="hotpink", lw=1.5, label="height line g = 0")
    ax.plot(1.0, 0.0, "s", color="tab:green", ms=8, label="goal")
    ax.set_aspect("equal")
    ax.set_xlim(-1.5, 1.5)
    ax.set_ylim(-1.2, 1.5)


def plot_error_correction(K_c: float = 100.0, alpha: float = 0.5, offset: float = 0.05, seconds: float = 2.0):
    """Path on the track (left) and |f| against time (right, log scale)."""
    d = error_correction_data(K_c, alpha, offset, seconds)
    fig, (left, right) = _figure(ncols=2, width=4.5, height=4.0)
    _draw_track(left)
    left.plot(d["q"][:, 0], d["q"][:, 1], color="red", lw=1.5, label="path")
    left.plot(*d["q"][0], "o", color="red", ms=5)
    left.legend(loc="lower left", fontsize=7)
    left.set_title(rf"$K_c$ = {K_c:.3g}, $\alpha$ = {alpha:.2f}", fontsize=9)
    right.semilogy(d["t"], np.maximum(d["abs_f"], 1e-12), color="tab:blue", label="|f(q)|")
    right.semilogy(
        d["t"], np.maximum(d["abs_c_f"], 1e-12), color="tab:orange", lw=1, label=r"$|f + K_f J_f \dot q|$ (Eq. 3.26)"
    )
    right.axvline(1.0 / K_c, color="tab:orange", ls=":", label=r"$1/K_c$")
    right.axvline(d["K_f"], color="tab:blue", ls=":", label=r"$K_f$")
    right.set_xlabel("time (s)")
    right.set_ylim(1e-10, 1)
    right.legend(fontsize=8)
    right.set_title("distance from the manifold", fontsize=9)
    return fig


def truncation_data(v_max: float = 1.0, a_max: float = 10.0, K_q: float = 20.0) -> dict:
    """The admissible band [a_l, a_u] of Algorithm 2.1, line 9, as a function of the joint speed."""
    from ..atacom import truncate_acceleration

    dq = np.linspace(-2 * v_max, 2 * v_max, 201)
    ones = np.ones_like(dq)
    upper = truncate_acceleration(np.full_like(dq, np.inf), dq, a_max * ones, v_max * ones, K_q * ones)
    lower = truncate_acceleration(np.full_like(dq, -np.inf), dq, a_max * ones, v_max * ones, K_q * ones)
    return {"dq": dq, "upper": upper, "lower": lower, "v_max": v_max, "a_max": a_max}


def plot_truncation(v_max: float = 1.0, a_max: float = 10.0, K_q: float = 20.0):
    """The band of accelerations left after truncation, against the joint speed."""
    d = truncation_data(v_max, a_max, K_q)
    fig, ax = _figure(width=6.0, height=3.2)
    ax.fill_between(d["dq"], d["lower"], d["upper"], color="tab:blue", alpha=0.25, label=r"admissible $\ddot q$")
    ax.plot(d["dq"], d["upper"], color="tab:blue", lw=1.5, label=r"$a_u$")
    ax.plot(d["dq"], d["lower"], color="tab:blue", lw=1.5, ls="--", label=r"$a_l$")
    for sign in (-1, 1):
        ax.axvline(sign * v_max, color="0.4", ls=":")
    ax.set_xlabel(r"joint speed $\dot q$")
    ax.set_ylabel(r"$\ddot q$ after truncation")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(rf"$v_{{max}}$ = {v_max:.3g}, $a_{{max}}$ = {a_max:.3g}, $K_q$ = {K_q:.3g}", fontsize=9)
    return fig


def csm_comparison_data(policy: str = "random", seconds: float = 4.0, seed: int = 0, backend: str = "pymunk") -> dict:
    """The same reference policy on the Circular Track with CSM (ATACOM) on and off (Section 5.7).

    Both runs start from the same seeded state. Returns, per mode, the path and the per-step
    violations |f| and g that ``info`` reports.
    """
    from .. import make

    runs = {}
    for csm in (True, False):
        env = make("circular_track", backend=backend, csm=csm, duration=seconds)
        policies = env.task.reference_policies(env)
        if policy not in policies:
            raise ValueError(f"unknown policy {policy!r}; choose one of {sorted(policies)}")
        act = policies[policy]
        obs, info = env.reset(seed=seed)
        path, abs_f, g, rewards = [obs[:2].copy()], [abs(info["f"][0])], [info["g"][0]], []
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            path.append(obs[:2].copy())
            abs_f.append(abs(info["f"][0]))
            g.append(info["g"][0])
            rewards.append(reward)
            done = terminated or truncated
        env.close()
        runs["on" if csm else "off"] = {
            "q": np.array(path),
            "abs_f": np.array(abs_f),
            "g": np.array(g),
            "R": float(np.sum(rewards)),
        }
    runs["t"] = np.arange(len(runs["on"]["abs_f"])) * env.task.dt
    return runs


def plot_csm_comparison(policy: str = "random", seconds: float = 4.0, seed: int = 0):
    """Paths with CSM on and off (left) and the violations |f| and max(g, 0) against time (right)."""
    d = csm_comparison_data(policy, seconds, seed)
    fig, (left, right) = _figure(ncols=2, width=4.5, height=4.0)
    _draw_track(left)
    styles = {"on": ("tab:red", "CSM on (ATACOM)"), "off": ("0.3", "CSM off (raw acceleration)")}
    for mode, (color, label) in styles.items():
        run = d[mode]
        left.plot(run["q"][:, 0], run["q"][:, 1], color=color, lw=1.2, label=f"{label}, R = {run['R']:.0f}")
        right.semilogy(d["t"], np.maximum(run["abs_f"], 1e-9), color=color, label=f"|f|, {label}")
        right.semilogy(d["t"], np.maximum(run["g"], 1e-9), color=color, ls="--", lw=1, label=f"max(g, 0), {label}")
    left.set_xlim(-3, 3)
    left.set_ylim(-3, 3)
    left.legend(loc="lower left", fontsize=7)
    left.set_title(f"policy '{policy}', seed {seed}", fontsize=9)
    right.set_ylim(1e-9, 1e2)
    right.set_xlabel("time (s)")
    right.legend(fontsize=6, loc="lower right")
    right.set_title("constraint violation", fontsize=9)
    return fig


# ---------------------------------------------------------------------------------- 04: the slack's sign
SLACK_RULES_SHOWN = ("signed", "canonical")


def reversal_steps(omega: np.ndarray, tol: float = 1e-6) -> list[int]:
    """The steps k at which the point turns round: omega[k] has the opposite sign of the last omega
    before it that was not ~0 (|omega| <= tol counts as standing still)."""
    steps, last = [], 0.0
    for k, w in enumerate(np.asarray(omega, float)):
        if abs(w) <= tol:
            continue
        if last and np.sign(w) != np.sign(last):
            steps.append(k)
        last = w
    return steps


def slack_sign_data(alpha: float = 1.0, seed: int = 0, steps: int | None = None, backend: str = "pymunk") -> dict:
    """A constant alpha on the Circular Track with the signed and the canonical slack, from the same start.

    ``slack="signed"`` integrates mu as Algorithm 2.1, line 10 prints it (mu in R^G, it may cross
    zero); ``"canonical"`` reflects it to |mu| after each step (``atacom.integrate_slack``). Only
    mu^2 / 2 enters c (Eq. 3.28), but J_c holds diag(mu) (Eq. 3.30), so the q-part of N_c scales
    with mu. Per rule: the states (for an animation), q, q_dot, mu, the angular velocity
    omega = x y_dot - y x_dot (> 0: counter-clockwise), ``tangential`` = the q-part of N_c alpha
    along the counter-clockwise tangent (-y, x) (what the action does, step by step), the steps at
    which the point turns round (:func:`reversal_steps`) and where it was then.
    """
    import copy

    from .. import make

    runs = {}
    for rule in SLACK_RULES_SHOWN:
        env = make("circular_track", backend=backend, slack=rule)
        base, controller = env.unwrapped, env.unwrapped.controller
        horizon = base.task.horizon if steps is None else int(steps)
        env.reset(seed=seed)
        states, mu, tangential = [copy.deepcopy(base.state)], [controller.mu.copy()], [np.nan]
        action = np.array([float(np.clip(alpha, -1.0, 1.0))])
        for _ in range(horizon):
            _, _, terminated, truncated, _ = env.step(action)
            states.append(copy.deepcopy(base.state))
            mu.append(controller.mu.copy())
            tangential.append(
                float(
                    (controller.last_basis[:2] @ (controller.alpha_scale * action))
                    @ np.array([-states[-2].q[1], states[-2].q[0]])
                )
            )
            if terminated or truncated:
                break
        env.close()
        q = np.array([s.q for s in states])
        dq = np.array([s.dq for s in states])
        omega = q[:, 0] * dq[:, 1] - q[:, 1] * dq[:, 0]
        turns = reversal_steps(omega)
        runs[rule] = {
            "states": states,
            "q": q,
            "dq": dq,
            "mu": np.array(mu)[:, 0],
            "omega": omega,
            "tangential": np.array(tangential),
            "reversals": turns,
            "at": [q[k] for k in turns],
        }
    dt = base.task.dt
    runs["t"] = np.arange(len(runs["signed"]["mu"])) * dt
    runs["dt"], runs["alpha"], runs["seed"] = dt, float(alpha), seed
    return runs


SLACK_COLOURS = {"signed": "tab:purple", "canonical": "tab:red"}
SLACK_LABELS = {"signed": "signed (Algorithm 2.1, line 10)", "canonical": "canonical (mu <- |mu|)"}


def plot_slack_sign(data: dict | None = None, alpha: float = 1.0, seed: int = 0):
    """The two paths on the track with their turning points (left), mu (middle) and what alpha does
    along the tangent (right), against time, turning points dashed."""
    d = slack_sign_data(alpha, seed) if data is None else data
    fig, (left, middle, right) = _figure(ncols=3, width=4.2, height=3.8)
    _draw_track(left)
    for rule in SLACK_RULES_SHOWN:
        run, colour = d[rule], SLACK_COLOURS[rule]
        left.plot(run["q"][:, 0], run["q"][:, 1], color=colour, lw=1.5, label=SLACK_LABELS[rule])
        for x, y in run["at"]:
            left.plot(x, y, "x", color=colour, ms=9, mew=2)
        middle.plot(d["t"], run["mu"], color=colour, lw=1.5, label=SLACK_LABELS[rule])
        right.plot(d["t"], run["tangential"], color=colour, lw=1.5, label=SLACK_LABELS[rule])
        for k in run["reversals"]:
            for axis in (middle, right):
                axis.axvline(d["t"][k], color=colour, ls="--", lw=0.8)
    left.plot(*d["signed"]["q"][0], "o", color="k", ms=5, label="start")
    left.legend(loc="lower left", fontsize=6)
    left.set_title(f"constant alpha = {d['alpha']:+.2g}, seed {d['seed']}: x = turning point", fontsize=9)
    for axis in (middle, right):
        axis.axhline(0, color="k", lw=0.5)
        axis.set_xlabel("time (s)")
    middle.set_ylabel(r"slack $\mu$")
    middle.set_title(r"$\mu$ (only $\mu^2/2$ enters $c$)", fontsize=9)
    right.set_ylabel(r"q-part of $N_c\,a_{max}\alpha$ along the tangent")
    right.set_title("what alpha does (> 0: counter-clockwise)", fontsize=9)
    right.legend(fontsize=7, loc="lower right")
    return fig


# ---------------------------------------------------------------------------------- 02: Polyak averaging
def polyak_data(tau: float = 1e-3, rate_hz: float = 250.0, seconds: float = 8.0, jump_at: float = 1.0) -> dict:
    """A target parameter following an online one by Eq. 3.10, one update per control step.

    The online parameter theta jumps from 0 to 1 at ``jump_at`` seconds and then wobbles (a
    seeded random walk, as SGD moves it); the target follows theta' <- tau theta + (1 - tau) theta'.
    After a jump the target has covered 1 - (1 - tau)^k of it after k updates: 63 % after the time
    constant 1 / tau updates, i.e. 1 / (tau rate_hz) seconds at one update per step.
    """
    if not 0.0 < tau <= 1.0:
        raise ValueError(f"tau must lie in (0, 1], got {tau}")
    if rate_hz <= 0 or seconds <= 0:
        raise ValueError(f"rate_hz and seconds must be positive, got {rate_hz}, {seconds}")
    steps = max(1, int(round(seconds * rate_hz)))
    t = np.arange(steps + 1) / rate_hz
    wobble = np.cumsum(np.random.default_rng(0).normal(0.0, 0.003, steps + 1))
    online = np.where(t >= jump_at, 1.0, 0.0) + wobble
    target = np.empty_like(online)
    target[0] = online[0]
    for k in range(steps):
        target[k + 1] = tau * online[k + 1] + (1.0 - tau) * target[k]
    return {
        "t": t,
        "online": online,
        "target": target,
        "time_constant_updates": 1.0 / tau,
        "time_constant_seconds": 1.0 / (tau * rate_hz),
        "jump_at": jump_at,
        "tau": tau,
    }


def plot_polyak(tau: float = 1e-3, rate_hz: float = 250.0, seconds: float = 8.0):
    """The online parameter and its Polyak-averaged target against time, with the time constant marked."""
    d = polyak_data(tau, rate_hz, seconds)
    fig, ax = _figure(width=7.0, height=3.2)
    ax.plot(d["t"], d["online"], color="0.5", lw=1, label=r"online $\theta$ (jumps, then wobbles)")
    ax.plot(d["t"], d["target"], color="tab:red", lw=2, label=r"target $\theta'$ (Eq. 3.10)")
    end = d["jump_at"] + d["time_constant_seconds"]
    if end <= d["t"][-1]:
        ax.axvline(end, color="tab:red", ls=":", label=rf"jump + $1/(\tau f)$ = {d['time_constant_seconds']:.3g} s")
    ax.set_xlabel("time (s), one update per control step")
    ax.set_ylabel("parameter value")
    ax.set_title(
        rf"$\tau$ = {tau:.3g} at {rate_hz:.4g} updates/s: the target averages over about "
        f"{d['time_constant_updates']:.0f} updates = {d['time_constant_seconds']:.3g} s",
        fontsize=9,
    )
    ax.legend(fontsize=8, loc="lower right")
    return fig


# ---------------------------------------------------------------------------------- 05: sparsity
def _default_actor(hidden=(100, 100), seed: int = 0):
    import torch

    from ..agents.networks import Actor

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return Actor(4, 1, hidden)  # the Circular Track's actor: state (x, y, x_dot, y_dot) -> alpha


def sparsity_data(zeta: float = 0.99, rounds: int = 3, net=None, include_bias: bool = True) -> dict:
    """What structured magnitude pruning to sparsity zeta in R rounds leaves of an actor.

    Each round removes k_l = ceil(q |A_l|) of the lowest-scoring alive units of each hidden layer
    (scores with the bias folded in, Eq. 3.59 and Algorithm 4.4 line 17; q of Eq. 3.60), never
    going below the target size (1 - zeta) n_l, and stops once rho_min <= 1 - zeta (Eq. 4.9):
    ``trikaya_lite.pruning.prune_round``, round after round. There is no training between the
    rounds here (K = 0), so the scores do not change and IMP ends with OSMP's survivors; only
    retraining between rounds (notebook 05) can change which units survive.

    ``net`` is an Actor (copied, masks reset to dense); the default is a seeded [100, 100] actor of
    the Circular Track. Returns the schedule, the survivors, the round each unit was removed in
    (0 for survivors), and neurons, parameters and FLOPs of the full network and the ticket.
    """
    import copy

    import torch

    from .. import pruning

    q = pruning.per_round_fraction(zeta, rounds)  # validates zeta and R
    net = _default_actor() if net is None else copy.deepcopy(net)
    net.set_row_masks(torch.ones(net.hidden[0]), torch.ones(net.hidden[1]))
    n = np.array(net.hidden)
    scores = [pruning.row_scores(layer, include_bias=include_bias).numpy().copy() for layer in (net.l1, net.l2)]
    removed_in = [np.zeros(size, dtype=int) for size in n]
    alive = [n.copy()]
    rounds_run = 0
    for r in range(1, rounds + 1):
        before = [net.mask1.numpy().copy(), net.mask2.numpy().copy()]
        pruning.prune_round(net, q, zeta, include_bias=include_bias)
        after = [net.mask1.numpy(), net.mask2.numpy()]
        for layer in range(2):
            removed_in[layer][(before[layer] > 0) & (after[layer] == 0)] = r
        alive.append(np.array([int(m.sum()) for m in after]))
        rounds_run = r
        if min(pruning.alive_fraction(net)) <= 1.0 - zeta + 1e-12:
            break
    keep = pruning.survivors(net)
    ticket = pruning.slice_ticket(net, keep)
    report = pruning.sparsity_report(net, ticket)
    return {
        "zeta": zeta,
        "rounds": rounds,
        "q": q,
        "rounds_run": rounds_run,
        "hidden": tuple(int(v) for v in n),
        "alive": np.array(alive),
        "ideal": n[None, :] * (1.0 - q) ** np.arange(rounds + 1)[:, None],
        "target": np.array(pruning.short_hidden(tuple(int(v) for v in n), zeta)),
        "scores": scores,
        "survivors": keep,
        "removed_in": removed_in,
        "ticket_hidden": ticket.hidden,
        "short_hidden": pruning.short_hidden(tuple(int(v) for v in n), zeta),
        "report": report,
        "obs_dim": net.obs_dim,
        "action_dim": net.action_dim,
    }


def plot_sparsity(zeta: float = 0.99, rounds: int = 3, net=None):
    """The schedule (left), what the ticket saves (middle) and which neurons survive (right)."""
    from matplotlib import colormaps

    d = sparsity_data(zeta, rounds, net)
    fig, (left, middle, right) = _figure(ncols=3, width=4.2, height=4.2)
    parameters = d["report"]["parameters"]
    fig.set_label(
        f"zeta = {zeta:.3g}, R = {rounds}: ticket {list(d['ticket_hidden'])} of the full "
        f"{list(d['hidden'])}, parameters {parameters['full']:,} -> {parameters['ticket']:,}"
    )
    # the schedule
    r = np.arange(len(d["alive"]))
    for layer, color, style, size in ((0, "tab:blue", "-", 9), (1, "tab:orange", "--", 5)):
        left.plot(
            r,
            d["alive"][:, layer],
            style,
            color=color,
            lw=2,
            marker="o",
            ms=size,
            label=f"layer {layer + 1}: alive units",
        )
    ideal_r = np.arange(rounds + 1)
    left.plot(ideal_r, d["ideal"][:, 0], ls="--", color="0.4", lw=1, label=r"$(1-q)^r\,n_1$ (Eq. 3.60)")
    left.axhline(d["target"][0], color="tab:red", ls=":", lw=1, label=rf"target $(1-\zeta)\,n$ = {d['target'][0]}")
    left.set_yscale("log")
    left.set_xlabel("pruning round r")
    left.set_ylabel("alive units")
    left.set_xticks(ideal_r)
    left.set_title(
        rf"$\zeta$ = {zeta:.3g}, R = {rounds}: q = {d['q']:.3f} per round; stops after round "
        f"{d['rounds_run']}",
        fontsize=9,
    )
    left.legend(fontsize=7)
    # the savings
    rep = d["report"]
    kinds = ["neurons", "parameters", "FLOPs"]
    full = [sum(v["full"] for v in rep["neurons"].values()), rep["parameters"]["full"], rep["flops"]["full"]]
    small = [sum(v["ticket"] for v in rep["neurons"].values()), rep["parameters"]["ticket"], rep["flops"]["ticket"]]
    x = np.arange(3)
    middle.bar(x - 0.2, full, 0.4, color="0.6", label=f"full {list(d['hidden'])}")
    middle.bar(x + 0.2, small, 0.4, color="tab:green", label=f"ticket {list(d['ticket_hidden'])}")
    for i in range(3):
        middle.text(
            x[i] + 0.2, small[i], f"-{100 * (1 - small[i] / full[i]):.1f} %", ha="center", va="bottom", fontsize=8
        )
    middle.set_yscale("log")
    middle.set_xticks(x, kinds)
    middle.set_title("actor: hidden neurons, parameters, FLOPs per forward", fontsize=9)
    low = min(small) / 3.0
    middle.set_ylim(low, max(full) * (max(full) / low) ** 0.4)  # the top 30 % of the log axis free for the legend
    middle.legend(fontsize=7, loc="upper left")
    # which neurons survive
    cmap = colormaps["viridis"]
    n_in, n_out = d["obs_dim"], d["action_dim"]
    columns = [(n_in, None), (d["hidden"][0], 0), (d["hidden"][1], 1), (n_out, None)]
    ys = [np.linspace(0.05, 0.95, size) if size > 1 else np.array([0.5]) for size, _ in columns]
    keep1, keep2 = d["survivors"]
    edges = n_in * len(keep1) + len(keep1) * len(keep2) + len(keep2) * n_out
    alpha, big = min(0.7, 40.0 / edges), 50 if max(len(keep1), len(keep2)) <= 12 else 12
    for (a, ka), (b, kb) in (((0, range(n_in)), (1, keep1)), ((1, keep1), (2, keep2)), ((2, keep2), (3, range(n_out)))):
        for i in ka:
            for j in kb:
                right.plot([a, b], [ys[a][i], ys[b][j]], color="tab:green", lw=0.6, alpha=alpha)
    for column, (size, layer) in enumerate(columns):
        if layer is None:
            right.scatter(np.full(size, column), ys[column], s=30, color="0.2", zorder=3)
            continue
        removed = d["removed_in"][layer]
        dead = removed > 0
        right.scatter(
            np.full(dead.sum(), column),
            ys[column][dead],
            s=6,
            color=cmap(0.15 + 0.7 * (removed[dead] - 1) / max(d["rounds_run"] - 1, 1)),
            zorder=3,
        )
        right.scatter(
            np.full((~dead).sum(), column), ys[column][~dead], s=big, color="tab:red", edgecolor="k", lw=0.5, zorder=4
        )
    right.set_xticks(
        range(4),
        ["state", f"layer 1\n{len(keep1)}/{d['hidden'][0]}", f"layer 2\n{len(keep2)}/{d['hidden'][1]}", "action"],
    )
    right.set_yticks([])
    right.set_xlim(-0.4, 3.4)
    right.set_title(
        "survivors (red) and their connections; small dots: pruned,\ncoloured by round (dark = first)", fontsize=9
    )
    return fig
