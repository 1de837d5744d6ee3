"""The graders of practices 07, 08 and 10: each accepts the solution, rejects the blank stub and every mutant with a
message that says what went wrong, and compares with the package's own implementation."""

from __future__ import annotations

import numpy as np
import pytest

from course_notebooks import ROOT, SOLUTIONS, exercises_of, namespace_of, solution_lines
from mutants import m07_planar_hit_defend, m08_iiwa_hit, m10_deployment
from trikaya_lite.course import checks

PRACTICES = {
    "07_planar_hit_defend": m07_planar_hit_defend,
    "08_iiwa_hit": m08_iiwa_hit,
    "10_deploying_tiny_tickets": m10_deployment,
}
GRADED = [
    (name, checker, graded)
    for name in PRACTICES
    for checker, _, graded in exercises_of(ROOT / "solutions" / f"{name}.ipynb")
]
MUTANTS = [
    (checker, mutant) for module in PRACTICES.values() for checker, found in module.MUTANTS.items() for mutant in found
]
SECRET = [line for name in PRACTICES for line in solution_lines(ROOT / "solutions" / f"{name}.ipynb")]


@pytest.fixture(scope="module")
def namespaces() -> dict:
    return {
        (folder, name): namespace_of(ROOT / folder / f"{name}.ipynb")
        for folder in ("solutions", "exercises")
        for name in PRACTICES
    }


def test_each_new_practice_grades_its_exercises_once_and_each_has_mutants():
    for name, module in PRACTICES.items():
        graded = [checker for checker, _, _ in exercises_of(ROOT / "solutions" / f"{name}.ipynb")]
        assert len(graded) >= 3 and len(set(graded)) == len(graded), name
        assert sorted(graded) == sorted(module.MUTANTS), name
        assert all(len(module.MUTANTS[checker]) >= 2 for checker in graded), name


def test_the_course_has_at_least_34_graded_exercises():
    """Issue 20 §4: 07, 08 and 10 gain practice; every lecture 01-10 but none of 00 has a practice notebook."""
    count = sum(len(exercises_of(path)) for path in SOLUTIONS)
    assert count >= 34, count
    assert sorted(p.name[:2] for p in SOLUTIONS) == [f"{i:02d}" for i in range(1, 11)]


@pytest.mark.parametrize("name, checker, graded", GRADED, ids=[f"{n[:2]}-{c}" for n, c, _ in GRADED])
def test_the_checker_accepts_the_solution_and_rejects_the_stub(name, checker, graded, namespaces, capsys):
    exec(graded, dict(namespaces[("solutions", name)]))
    assert "passed" in capsys.readouterr().out
    with pytest.raises(AssertionError, match="not implemented yet"):
        exec(graded, dict(namespaces[("exercises", name)]))


@pytest.mark.parametrize("checker, mutant", MUTANTS, ids=[f"{c}-{m.__name__}" for c, m in MUTANTS])
def test_the_checker_rejects_the_mutant_and_says_why(checker, mutant):
    with pytest.raises(AssertionError) as failure:
        checks.CHECKERS[checker](mutant)
    message = str(failure.value)
    assert f"{checker.removeprefix('check_')}(" in message and "expected" in message and "got" in message
    assert "hint:" in message or "differs" in message, "a hint, or which entries differ and by how much"
    assert not [line for line in SECRET if line in message]


def test_most_mutants_are_recognised_by_a_hint():
    hinted = 0
    for checker, mutant in MUTANTS:
        try:
            checks.CHECKERS[checker](mutant)
        except AssertionError as error:
            hinted += "hint:" in str(error)
    assert hinted >= len(MUTANTS) - 2, (hinted, len(MUTANTS))


# ---------------------------------------------------------------------- they grade what the package does
def test_the_alpha_grader_agrees_with_the_striker(namespaces):
    """The student's alpha_for, given Atacom.project's drift and N_c, is the controller's alpha_for: the
    striker's own action on a Planar Hit start state."""
    from trikaya_lite import make

    env = make("planar_hit")
    obs, _ = env.reset(seed=1)
    q, dq = env.task.joints_from_observation(obs)
    ddq = np.array([3.0, -2.0, 1.0])
    drift, _, N_c = env.controller.project(q, dq, np.zeros(env.controller.action_dim))
    mine = namespaces[("solutions", "07_planar_hit_defend")]["alpha_for"](drift, N_c, env.controller.alpha_scale, ddq)
    np.testing.assert_allclose(mine, env.controller.alpha_for(q, dq, ddq), atol=1e-12)


def test_the_iiwa_solutions_match_the_constraint_set_the_env_uses(namespaces):
    from trikaya_lite import make
    from trikaya_lite.tasks.iiwa_hit import start_configuration

    env = make("iiwa_hit")
    env.reset(seed=0)
    q, dq = env.unwrapped.state.q, env.unwrapped.state.dq + 0.3
    values = env.task.constraints.evaluate(q, dq)
    solved, q7 = namespaces[("solutions", "08_iiwa_hit")], float(start_configuration()[6])
    np.testing.assert_allclose(solved["on_table_jacobian"](q, q7), values.J_f, atol=1e-9)
    np.testing.assert_allclose(solved["on_table_curvature"](q, dq, q7), values.b_f, atol=1e-9)


def test_the_deployment_solutions_match_an_export_of_a_shipped_ticket(namespaces, tmp_path):
    from trikaya_lite import deploy, pretrained
    from trikaya_lite.agents.networks import Actor
    from trikaya_lite.pruning import flops, parameter_count

    agent = pretrained.load_agent("circular_track", "ticket")
    p, meta = deploy.load_arrays(deploy.export_actor(agent, tmp_path / "ticket.npz"))
    solved = namespaces[("solutions", "10_deploying_tiny_tickets")]
    obs = np.random.default_rng(0).uniform(agent.obs_low, agent.obs_high, (5, agent.obs_dim))
    np.testing.assert_allclose(solved["numpy_forward"](p, obs), deploy.forward(p, obs), atol=1e-6)
    same_size = Actor(agent.obs_dim, agent.action_dim, tuple(meta["hidden"]))
    assert solved["forward_flops"](p) == flops(same_size)
    assert solved["actor_memory"](p) == (parameter_count(same_size), 4 * parameter_count(same_size))
