"""The graders: each accepts the reference solution, rejects the blank stub and every mutant, with a useful hint."""

from __future__ import annotations

import numpy as np
import pytest

import mutants
from course_notebooks import EXERCISES, SOLUTIONS, exercises_of, namespace_of, solution_lines
from trikaya_lite.course import checks

GRADED = [(path, checker, graded) for path in SOLUTIONS for checker, _, graded in exercises_of(path)]
SECRET_LINES = [line for path in SOLUTIONS for line in solution_lines(path)]
MUTANTS = [(name, mutant) for name, found in mutants.ALL.items() for mutant in found]


def _ids(cases):
    return [f"{path.stem}-{checker}" for path, checker, _ in cases]


def _assert_reveals_no_solution(message: str) -> None:
    leaked = [line for line in SECRET_LINES if line in message]
    assert not leaked, f"the message shows solution code: {leaked}"


def test_the_practice_notebooks_have_graded_exercises():
    assert SOLUTIONS, "no solution notebooks found"
    assert len(GRADED) >= 2 * len(SOLUTIONS)


@pytest.mark.parametrize("path, checker, graded", GRADED, ids=_ids(GRADED))
def test_checker_accepts_the_reference_solution(path, checker, graded, capsys):
    namespace = namespace_of(path)
    exec(graded, namespace)
    assert "passed" in capsys.readouterr().out


@pytest.mark.parametrize("path, checker, graded", GRADED, ids=_ids(GRADED))
def test_checker_rejects_the_blank_stub(path, checker, graded):
    exercise = path.parents[1] / "exercises" / path.name
    namespace = namespace_of(exercise)
    with pytest.raises(AssertionError, match="not implemented yet") as failure:
        exec(graded, namespace)
    _assert_reveals_no_solution(str(failure.value))


@pytest.mark.parametrize("checker, mutant", MUTANTS, ids=[f"{n}-{m.__name__}" for n, m in MUTANTS])
def test_checker_rejects_the_mutant(checker, mutant, capsys):
    with pytest.raises(AssertionError) as failure:
        checks.CHECKERS[checker](mutant)
    message = str(failure.value)
    function = checker.removeprefix("check_")
    assert f"{function}(" in message, "the hint must name the call that failed"
    assert "expected" in message and "got" in message, "the hint must say what was expected and what came back"
    _assert_reveals_no_solution(message)
    assert "passed" not in capsys.readouterr().out


def test_every_checker_has_mutants_and_is_used():
    used = {checker for _, checker, _ in GRADED}
    for name in checks.CHECKERS:
        assert mutants.ALL.get(name), f"{name} has no mutant in tests/mutants"
        assert name in used, f"{name} is not called by any solution notebook"
    assert set(mutants.ALL) <= set(checks.CHECKERS), "mutants for a checker that does not exist"


def test_every_checker_has_a_title():
    for name, checker in checks.CHECKERS.items():
        assert checker.title.startswith("Exercise: "), name


def test_a_checker_explains_a_call_instead_of_a_function():
    with pytest.raises(AssertionError, match="pass your function itself"):
        checks.check_horizon_seconds(0.4)


def test_a_checker_reports_the_students_exception_with_the_input():
    def broken(gamma, dt):
        raise ZeroDivisionError("oops")

    with pytest.raises(AssertionError, match=r"horizon_seconds\(gamma=0.99, dt=0.004\) raised ZeroDivisionError: oops"):
        checks.check_horizon_seconds(broken)


def test_a_checker_rejects_a_result_that_is_not_numbers():
    with pytest.raises(AssertionError, match="not an array of numbers"):
        checks.check_horizon_seconds(lambda gamma, dt: "0.4 seconds")


def test_a_checker_rejects_non_finite_values():
    with pytest.raises(AssertionError, match="not finite"):
        checks.check_circle_curvature(lambda q, dq: np.array([np.nan]))


def test_a_vector_answer_may_be_a_scalar_but_a_matrix_must_have_its_shape():
    checks.check_horizon_seconds(lambda gamma, dt: np.array([dt / (1 - gamma)]))  # (1,) for a scalar: fine
    with pytest.raises(AssertionError, match=r"expected an array of shape \(1, 2\), got shape \(2,\)"):
        checks.check_circle_jacobian(lambda q: 2 * np.asarray(q))


def test_the_inputs_of_the_last_failure_are_kept_for_the_student():
    with pytest.raises(AssertionError, match="last_failure"):
        checks.check_bellman_backup(mutants.m01_returns_bellman.backup_no_discount)
    assert checks.last_failure["function"] == "bellman_backup"
    assert set(checks.last_failure["args"]) == {"Q", "P", "R", "policy", "gamma"}


def test_a_correct_answer_that_overwrites_its_inputs_still_passes(capsys):
    def tidy(J_c, c, psi, N_c, alpha, K_c, a_max):
        answer = -np.linalg.pinv(J_c) @ (K_c * c + psi) + N_c @ (a_max * alpha)
        for array in (J_c, c, psi, N_c, alpha, K_c):
            array[...] = 0.0  # students' in-place edits must not change what the checker compares with
        return answer

    checks.check_tangent_acceleration(tidy)
    assert "passed" in capsys.readouterr().out


def test_exercise_notebooks_exist_for_every_solution():
    assert [p.name for p in EXERCISES] == [p.name for p in SOLUTIONS]


# ---------------------------------------------------------------------------------- the torch checkers (02, 05)
def test_importing_the_checkers_does_not_import_torch():
    import subprocess
    import sys

    code = "import sys, trikaya_lite.course.checks; print('torch' in sys.modules)"
    assert (
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
        == "False"
    )


def test_other_correct_soft_updates_pass(capsys):
    import torch

    def with_lerp(target, source, tau):
        with torch.no_grad():
            for t, s in zip(target.parameters(), source.parameters()):
                t.lerp_(s, tau)

    def via_state_dict(target, source, tau):
        mixed = {k: tau * v + (1 - tau) * target.state_dict()[k] for k, v in source.state_dict().items()}
        target.load_state_dict(mixed)

    checks.check_soft_update(with_lerp)
    checks.check_soft_update(via_state_dict)
    assert capsys.readouterr().out.count("passed") == 2


def test_a_bellman_target_may_come_back_as_numpy(capsys):
    import torch

    def as_numpy(reward, next_obs_n, terminated, truncated, actor_target, critic_target, gamma):
        with torch.no_grad():
            q = critic_target(next_obs_n, actor_target(next_obs_n))
        return (reward + gamma * (1 - terminated) * q).numpy()

    checks.check_bellman_target(as_numpy)
    assert "passed" in capsys.readouterr().out


def test_an_actor_loss_that_is_only_a_number_is_rejected_for_its_gradient():
    def number(actor, critic, obs_n):
        return -critic(obs_n, actor(obs_n)).mean().detach().item()

    with pytest.raises(AssertionError, match="without a gradient"):
        checks.check_actor_loss(number)


def test_an_actor_loss_that_was_already_backpropagated_is_explained():
    def backward_inside(actor, critic, obs_n):
        loss = -critic(obs_n, actor(obs_n)).mean()
        loss.backward()
        return loss

    with pytest.raises(AssertionError, match="return the loss"):
        checks.check_actor_loss(backward_inside)


def test_a_sliced_ticket_must_be_six_arrays():
    with pytest.raises(AssertionError, match=r"expected 6 arrays .* got tuple of length 4"):
        checks.check_slice_ticket(lambda W1, b1, W2, b2, W3, b3, keep1, keep2: (W1, b1, W2, b2))


def test_a_prune_mask_that_edits_the_mask_in_place_still_passes(capsys):
    import math

    import torch

    def in_place(scores, mask, q):
        alive = int(mask.sum())
        k = min(math.ceil(q * alive), alive - 1)
        order = torch.argsort(torch.where(mask > 0, scores, torch.full_like(scores, math.inf)))
        mask[order[:k]] = 0.0  # edits the checker's copy, which is fine
        return mask

    checks.check_prune_mask(in_place)
    assert "passed" in capsys.readouterr().out


def test_the_torch_checkers_keep_the_inputs_of_the_last_failure():
    with pytest.raises(AssertionError):
        checks.check_slice_ticket(mutants.m05_pruning.slice_rows_only)
    assert checks.last_failure["function"] == "slice_ticket"
    assert set(checks.last_failure["args"]) == {"W1", "b1", "W2", "b2", "W3", "b3", "keep1", "keep2"}


# ---------------------------------------------------------------------------------- 04: the canonical slack step
def test_the_canonical_slack_grader_rejects_the_stub_and_names_line_10_for_the_signed_slack():
    """Issue 20, section 4: the stub is 'not implemented yet'; Algorithm 2.1's line 10 as printed (mu may turn
    negative) and a clamp at 0 are rejected with hints that say why."""
    from mutants.m04_atacom import slack_clamped, slack_signed

    def stub(mu, mu_dot, dt):
        raise NotImplementedError()

    with pytest.raises(AssertionError, match="not implemented yet"):
        checks.check_canonical_slack_step(stub)
    with pytest.raises(AssertionError, match=r"line 10 as printed: mu crossed zero") as signed:
        checks.check_canonical_slack_step(slack_signed)
    assert "mu=[0.05]" in str(signed.value) and "expected [0.15]" in str(signed.value)
    with pytest.raises(AssertionError, match="clamping at 0 is not reflecting"):
        checks.check_canonical_slack_step(slack_clamped)


def test_the_canonical_slack_grader_accepts_the_packages_rule(capsys):
    from trikaya_lite.atacom import integrate_slack

    checks.check_canonical_slack_step(lambda mu, mu_dot, dt: integrate_slack(mu, mu_dot, dt))
    assert "passed (6 cases)" in capsys.readouterr().out
