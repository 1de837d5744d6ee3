"""docs/RESULTS.md generator (issue 10 §2): the verdict rule and a page rendered from a real (tiny) sweep."""
import pytest

from trikaya_lite.experiment import results
from trikaya_lite.experiment.sweep import load_sweep, run_sweep


def test_judge_greater_follows_the_sign_of_the_confidence_interval():
    assert results.judge([5, 6, 7, 8, 9], [1, 2, 3, 4, 5], "greater")[0] == "reproduced"
    assert results.judge([1, 2, 3, 4, 5], [5, 6, 7, 8, 9], "greater")[0] == "contradicted"
    verdict, detail = results.judge([1, 5, 2, 6, 3], [4, 2, 5, 1, 4], "greater")
    assert verdict == "inconclusive"
    assert detail["ci95"][0] < 0 < detail["ci95"][1] and detail["n"] == 5


def test_judge_parity_names_the_side_of_a_detected_difference():
    assert results.judge([1, 2, 3, 4, 5], [5, 6, 7, 8, 9], "parity")[0] == "contradicted (lower)"
    assert results.judge([5, 6, 7, 8, 9], [1, 2, 3, 4, 5], "parity")[0] == "contradicted (higher)"
    assert results.judge([1, 5, 2, 6, 3], [4, 2, 5, 1, 4], "parity")[0] == "not contradicted"
    with pytest.raises(ValueError, match="'bigger'"):
        results.judge([1, 2], [2, 1], "bigger")


def test_judge_gives_no_verdict_below_three_seeds():
    assert results.judge([5, 6], [1, 2], "greater")[0] == "too few seeds (2)"
    assert results.judge([5], [1], "parity")[0] == "too few seeds (1)"


def test_judge_pairs_by_seed():
    # every seed's A exceeds its own B by 1 although the samples overlap unpaired
    a, b = [10, 20, 30, 40, 50], [9, 19, 29, 39, 49]
    verdict, detail = results.judge(a, b, "greater")
    assert verdict == "reproduced" and detail["mean_diff"] == pytest.approx(1.0) and detail["p_paired"] == 1.0


def test_page_is_rendered_from_the_sweep_logs(tmp_path):
    out = tmp_path / "main"
    run_sweep(load_sweep({"preset": "test", "tasks": ["circular_track"], "seeds": [0, 1], "out": str(out)}),
              workers=1, quiet=True)
    data = results.cell_data(out / "circular_track_csm-on_z0.99", [0, 1])
    page = results.render(out, sparsity=out, machine="test machine")
    assert "### Circular Track" in page and "test machine" in page
    assert "## Sparsity sweep" in page and "ζ = 0.99" in page
    # the measured final J of the ticket appears as computed from the logs
    median = sorted(data["ticket"]["final_J"])
    assert f"{(median[0] + median[1]) / 2:.1f} (mean" in page
    assert "median J 21.0 vs 17.8" in page     # the thesis's Fig. 5.2 medians, quoted
    assert set(data["reference"]) >= {"zero", "random"}
