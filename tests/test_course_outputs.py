"""course.outputs: what a lecture's executed outputs must not show (the root conftest applies it to nbval's run)."""

from __future__ import annotations

import nbformat
import pytest

from trikaya_lite.course.outputs import _REPOSITORY, notebook_problems, output_problems


def stream(text, name="stdout"):
    return nbformat.v4.new_output("stream", name=name, text=text)


def display(text, mime="text/plain"):
    return nbformat.v4.new_output("display_data", data={mime: text})


@pytest.mark.parametrize(
    "output, what",
    [
        (stream("UserWarning: Converting a tensor with requires_grad=True to a scalar", "stderr"), "stderr"),
        (stream("/x/y.py:3: DeprecationWarning: old\n"), "a warning"),
        (stream("time_to_hit nan\n"), "nan"),
        (display("J = NaN"), "nan"),
        (display("| hit | -nan |", "text/markdown"), "nan"),
        (
            stream("regenerate with: python -m trikaya_lite.pretrained /work/sweep/trikaya_lite/results/main\n"),
            "an absolute path",
        ),
        (stream("saved to /tmp/trikaya_10_abc/actor.npz\n"), "an absolute path"),
        (display(f"<p>{_REPOSITORY}/docs/RESULTS.md</p>", "text/html"), "an absolute path"),
    ],
)
def test_each_kind_of_noise_is_named(output, what):
    problems = output_problems([output])
    assert len(problems) == 1 and problems[0].startswith(what), problems


@pytest.mark.parametrize(
    "text",
    [
        "time_to_hit no hit; J 42.1, R 737",
        "the nanosecond clock: 120 ns per call; finance; Nancy",
        "math.nan is written 'nan' in code; np.isnan(x)",
        "see docs/RESULTS.md and trikaya_lite/pretrained/sweeps/main.yaml; 3/4 of the seeds; km/h",
    ],
)
def test_ordinary_output_passes(text):
    assert output_problems([stream(text), display(text)]) == []


def test_a_notebook_lists_its_cells_by_index_and_id():
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell("nan"), nbformat.v4.new_code_cell("x"), nbformat.v4.new_code_cell("y")]
    nb.cells[2].outputs = [stream("mean nan")]
    found = notebook_problems(nb)
    assert len(found) == 1 and found[0].startswith(f"cell 2 ({nb.cells[2].id}): nan")


def test_an_embedded_animation_is_not_read_as_text():
    """An animation's frames are base64 in the HTML (08's, measured): "/nan/" or "/tmp/" there is chance, not output;
    a nan the page shows beside them is still named."""
    frames = 'frames[0] = "data:image/png;base64,XHoQDDx09lG+gYg1Vjcu/zb6Dh/nan/w+b77\\\n/tmp/4foeDRD3=";'
    assert output_problems([display(f"<script>{frames}</script>", "text/html")]) == []
    problems = output_problems([display(f"<script>{frames}</script><p>J = nan</p>", "text/html")])
    assert len(problems) == 1 and problems[0].startswith("nan"), problems
