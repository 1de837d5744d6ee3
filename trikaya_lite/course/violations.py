"""Where and why a trained agent leaves the constraint manifold with ATACOM on (notebook 08).

ATACOM (Algorithm 2.1, line 8) chooses q_ddot so that the viability constraint decays,
c_dot = -K_c c, *at the instant it is computed*. The engine then holds that q_ddot for the whole
control period Delta T (a zero-order hold: 1/50 s on the hockey tasks, several physics steps) while
the constraints are curved in q, so between two controller calls the state can drift off the
manifold; velocity truncation (line 9) and saturated tangent coordinates alpha change q_ddot further.
:func:`violation_causes` separates these by re-running the same agent from the same start states:

* ``once per period``: Algorithm 2.1 as the thesis runs it, ATACOM once per control period (whatever rate the
  agent trained with: an agent trained at the physics rate, ``atacom_rate='physics'``, is run here under the
  thesis's controller, and the result says so);
* ``ATACOM k x faster``: the policy still decides once per Delta T, its alpha is held for k ATACOM
  steps of Delta T / k (the controller re-reads the state and re-projects alpha k times per decision;
  K_c = k / Delta T, so K_c Delta T stays 1 per ATACOM step as the task's default);
* ``no velocity truncation``: v_max x 100, so line 9 never clips.

:func:`violation_trace` records one such episode step by step (every g_i, whether alpha was
saturated, whether truncation changed q_ddot); :func:`plot_violation_causes` draws the result.
"""

from __future__ import annotations

import numpy as np

from ..atacom import truncate_acceleration
from .replays import _policy

__all__ = ["VARIANTS", "describe_causes", "plot_violation_causes", "violation_causes", "violation_trace"]

SATURATED = 0.999  # |alpha_i| at or above this counts as saturated
NO_TRUNCATION_SCALE = 100.0
VARIANTS = ("once per period", "ATACOM faster", "no velocity truncation")
VARIANT_COLOURS = {"once per period": "tab:red", "ATACOM faster": "tab:blue", "no velocity truncation": "tab:purple"}


def violation_trace(env, policy, seed: int = 0, hold: int = 1, max_steps: int | None = None) -> dict:
    """One episode with ATACOM on, step by step: every g_i(q), saturation of alpha, truncation of q_ddot.

    The policy is asked for an action every ``hold`` control steps of ``env`` and its action is held in
    between (``hold=1``: every step). Returns ``t`` (steps + 1,), ``g`` (steps + 1, G) with row 0 the start
    state, ``g_names``, ``saturated`` and ``truncated`` (steps,) booleans (any |alpha_i| >= 0.999; line 9
    changed q_ddot), ``decisions`` (how often the policy was asked) and ``ended_early``.
    """
    if int(hold) != hold or hold < 1:
        raise ValueError(f"hold must be a positive whole number of control steps, got {hold!r}")
    base = env.unwrapped
    if not base.csm:
        raise ValueError("violation_trace needs an env with csm=True (ATACOM on): with csm=False nothing projects")
    controller = base.controller
    obs, info = env.reset(seed=seed)
    g, saturated, truncated, decisions = [info["g"]], [], [], 0
    action = None
    while True:
        if len(saturated) % hold == 0:
            action = np.clip(np.asarray(policy(obs), dtype=float), -1.0, 1.0)
            decisions += 1
        dq = base.state.dq.copy()
        obs, _, terminated, truncated_episode, info = env.step(action)
        raw = controller.last_ddq_untruncated
        clipped = truncate_acceleration(raw, dq, controller.a_max, controller.v_max, controller.K_q)
        truncated.append(bool(np.any(clipped != raw)))
        saturated.append(bool(np.any(np.abs(action) >= SATURATED)))
        g.append(info["g"])
        if terminated or truncated_episode or (max_steps is not None and len(saturated) >= max_steps):
            break
    steps = len(saturated)
    return {
        "t": np.arange(steps + 1) * base.task.dt,
        "g": np.array(g, dtype=float).reshape(steps + 1, -1),
        "g_names": list(base.task.constraints.g_names),
        "saturated": np.array(saturated),
        "truncated": np.array(truncated),
        "decisions": decisions,
        "ended_early": steps < base.task.horizon and (max_steps is None or steps < max_steps),
    }


def _summary(trace: dict) -> dict:
    worst = trace["g"].max(axis=0)
    violated = np.flatnonzero(trace["g"].max(axis=1) > 0)
    return {
        "max_g": float(worst.max()),
        "worst": trace["g_names"][int(np.argmax(worst))],
        "first_violation_s": float(trace["t"][violated[0]]) if violated.size else None,
        "saturated": float(trace["saturated"].mean()),
        "truncated": float(trace["truncated"].mean()),
        "ended_early": bool(trace["ended_early"]),
    }


def violation_causes(
    agent,
    task: str = "iiwa_hit",
    seeds=(0, 1, 2),
    faster: int = 5,
    backend: str = "pymunk",
    max_steps: int | None = None,
) -> dict:
    """The same agent and start states under the three variants of the module docstring.

    ``faster`` (k) divides the control period for ATACOM; Delta T / k must stay a whole multiple of the
    task's physics step. Returns ``{"traces": {variant: {seed: trace}}, "summary": {variant: {seed:
    {max_g, worst, first_violation_s, saturated, truncated, ended_early}}}, "dt", "atacom_dt", "faster",
    "trained_rate"}`` (``trained_rate``: the ATACOM rate the agent trained with, from its env settings).
    ``max_steps`` (control periods of the policy) shortens every episode alike.
    """
    from ..pretrained import make_for

    if int(faster) != faster or faster < 2:
        raise ValueError(f"faster must be a whole number >= 2 (ATACOM steps per policy decision), got {faster!r}")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds must name at least one start state")
    policy = _policy(agent)
    probe = make_for(task, agent, backend=backend, csm=True, atacom_rate="control")
    dt, sim_dt = probe.unwrapped.task.dt, probe.unwrapped.task.sim_dt
    probe.close()
    atacom_dt = dt / faster
    if abs(round(atacom_dt / sim_dt) * sim_dt - atacom_dt) > 1e-12 or atacom_dt < sim_dt - 1e-12:
        raise ValueError(
            f"faster={faster}: Delta T / k = {atacom_dt:g} s is not a whole multiple of {task}'s "
            f"physics step {sim_dt:g} s; choose k dividing {round(dt / sim_dt)}"
        )
    settings = {
        "once per period": ({}, 1, 1.0),
        "ATACOM faster": ({"dt": atacom_dt, "sim_dt": sim_dt}, faster, 1.0),
        "no velocity truncation": ({}, 1, NO_TRUNCATION_SCALE),
    }
    traces: dict = {}
    for name, (kwargs, hold, v_scale) in settings.items():
        traces[name] = {}
        for seed in seeds:
            env = make_for(task, agent, backend=backend, csm=True, atacom_rate="control", **kwargs)
            env.unwrapped.controller.v_max = env.unwrapped.controller.v_max * v_scale
            steps = None if max_steps is None else max_steps * hold
            traces[name][seed] = violation_trace(env, policy, seed=seed, hold=hold, max_steps=steps)
            env.close()
    return {
        "task": task,
        "dt": dt,
        "atacom_dt": atacom_dt,
        "faster": faster,
        "trained_rate": getattr(agent, "env_settings", {}).get("atacom_rate", "control"),
        "traces": traces,
        "summary": {name: {s: _summary(t) for s, t in per_seed.items()} for name, per_seed in traces.items()},
    }


def _label(result: dict, name: str) -> str:
    if name == "ATACOM faster":
        return f"ATACOM every {result['atacom_dt'] * 1e3:g} ms, the policy's alpha held {result['faster']} steps"
    if name == "once per period":
        trained = (
            "as the agent trained"
            if result.get("trained_rate", "control") == "control"
            else "the agent trained with ATACOM at every physics step"
        )
        return f"once per period: ATACOM every {result['dt'] * 1e3:g} ms ({trained})"
    return f"no velocity truncation (v_max x {NO_TRUNCATION_SCALE:g})"


def plot_violation_causes(result: dict, seed: int | None = None):
    """Left: max_i g_i(q) along one episode per variant; right: the episode's largest g per seed and variant."""
    from matplotlib.figure import Figure

    seeds = sorted(next(iter(result["traces"].values())))
    seed = seeds[0] if seed is None else seed
    if seed not in seeds:
        raise ValueError(f"seed {seed!r} was not run; run: {seeds}")
    fig = Figure(figsize=(11.5, 3.9), layout="constrained")
    left, right = fig.subplots(1, 2)
    for name, per_seed in result["traces"].items():
        trace = per_seed[seed]
        left.plot(trace["t"], trace["g"].max(axis=1), color=VARIANT_COLOURS[name], lw=1.5, label=_label(result, name))
    left.axhline(0.0, color="black", lw=0.8)
    left.set_xlabel("time (s)")
    left.set_ylabel(r"$\max_i\, g_i(q)$")
    left.set_title(f"start state {seed}: violated above 0", fontsize=9)
    left.legend(fontsize=7, loc="lower right")
    width = 0.8 / len(result["summary"])
    for k, (name, per_seed) in enumerate(result["summary"].items()):
        values = [per_seed[s]["max_g"] for s in seeds]
        right.bar(
            np.arange(len(seeds)) + (k - (len(result["summary"]) - 1) / 2) * width,
            values,
            width,
            color=VARIANT_COLOURS[name],
            label=name,
        )
    right.axhline(0.0, color="black", lw=0.8)
    right.set_xticks(range(len(seeds)), [f"start {s}" for s in seeds])
    right.set_ylabel("largest g over the episode")
    right.set_title("per start state: above 0 = the episode violated a constraint", fontsize=9)
    right.legend(fontsize=7)
    fig.suptitle(f"{result['task']}: where the trained agent leaves the manifold", fontsize=10)
    return fig


def describe_causes(result: dict) -> str:
    """The measurement of :func:`violation_causes` in sentences (markdown), every number from ``result``."""
    summary = result["summary"]
    seeds = sorted(summary["once per period"])
    n = len(seeds)

    def violated(name: str) -> list[int]:
        return [s for s in seeds if summary[name][s]["max_g"] > 0]

    lines = []
    for name in summary:
        bad = violated(name)
        worst = max(seeds, key=lambda s: summary[name][s]["max_g"])
        w = summary[name][worst]
        lines.append(
            f"- **{_label(result, name)}**: a constraint violated in {len(bad)} of {n} episodes; largest g "
            f"{w['max_g']:+.3f} ({w['worst']}, start state {worst})."
        )
    trained = summary["once per period"]
    sat = np.mean([trained[s]["saturated"] for s in seeds])
    trunc = np.mean([trained[s]["truncated"] for s in seeds])
    lines.append(
        f"\nOnce per period, alpha is saturated (some |alpha_i| >= {SATURATED}) in {100 * sat:.0f} % of the "
        f"steps and velocity truncation changes q_ddot in {100 * trunc:.0f} %."
    )
    bad_trained, bad_faster = violated("once per period"), violated("ATACOM faster")
    if bad_trained and not bad_faster:
        lines.append(
            f"The same decisions, re-projected every {result['atacom_dt'] * 1e3:g} ms, violate nothing: "
            "the violation comes from holding one ATACOM acceleration for a whole control period while "
            "the constraints curve under a fast-moving arm, not from the manifold itself."
        )
    elif bad_trained and len(bad_faster) < len(bad_trained):
        lines.append("Re-projecting more often removes some of the violations, not all: the hold is part of the cause.")
    elif bad_trained:
        lines.append("Re-projecting more often does not remove the violations: the hold is not their cause here.")
    else:
        lines.append("On these start states the agent violates nothing with ATACOM once per period.")
    if bad_trained:
        lower = sum(summary["no velocity truncation"][s]["max_g"] < trained[s]["max_g"] for s in seeds)
        role = (
            "adds to it"
            if lower == n
            else "is not what drives it"
            if lower == 0
            else "adds to it in some episodes and not in others"
        )
        lines.append(
            f"Without velocity truncation the largest g is lower in {lower} of {n} episodes: truncation {role}."
        )
    return "\n".join(lines)
