"""Every repository path that a page or a docstring cites exists: a moved or deleted file fails here, not in a reader's hands.

Sources: README.md, docs/*.md, the markdown cells of the notebooks (notebooks/, solutions/, exercises/), and the
docstrings (module, class, function) of every Python file of the package, the tests and the benchmarks.

What counts as a cited path, chosen so that prose does not trip it:
- a token that starts with a top-level folder of the repository (``trikaya_lite/``, ``docs/``, ``tests/``,
  ``benchmarks/``, ``notebooks/``, ``solutions/``, ``exercises/``, ``.ci/``) and is not part of a longer word or path
  (``/tmp/docs/x`` and ``my_tests/x`` are not citations);
- or one that starts with a subpackage of ``trikaya_lite`` (``agents/ddpg.py``, ``tasks/physics/pymunk_hockey.py``) and
  names a ``.py`` file: docstrings cite modules relative to the package; it is looked up under ``trikaya_lite/``.
A token stops at a character no path of this repository has (space, backtick, quote, bracket, comma, ``:``, so
``tests/test_atacom.py::test_name`` is checked as ``tests/test_atacom.py``); trailing dots are dropped. Templates and globs
(``seed_<k>/``, ``results/**/*.json``, ``{task}``, ``NN_name``) are not citations of one file and are skipped.
Paths that exist only at run time are listed in ``RUNTIME``.
"""

import ast
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOP = ("trikaya_lite", "docs", "tests", "benchmarks", "notebooks", "solutions", "exercises", ".ci")
SUBPACKAGES = tuple(sorted(p.parent.name for p in (ROOT / "trikaya_lite").glob("*/__init__.py")))
# Paths a page may cite that a run, a build or a benchmark writes and git ignores (a run's ``runs/...`` folder is not
# under a top-level folder above, so it never needs a line here). Keep it short: each entry must be cited somewhere.
RUNTIME: frozenset[str] = frozenset()

_CHARS = r"[\w.\-/*]"
_PATH = re.compile(rf"(?<![\w./\-])((?:{'|'.join(map(re.escape, TOP))})/{_CHARS}*)")
_MODULE = re.compile(rf"(?<![\w./\-])((?:{'|'.join(SUBPACKAGES)})/{_CHARS}*\.py)(?![\w/])")
_TEMPLATE_NEXT = set("<{[$")
_PLACEHOLDER = re.compile(r"\bNN\b|NN_|XX|\.\.\.")


def _cited(text: str):
    """(line number, path relative to the repository root) for every path ``text`` cites."""
    for number, line in enumerate(text.splitlines(), 1):
        for pattern, prefix in ((_PATH, ""), (_MODULE, "trikaya_lite/")):
            for match in pattern.finditer(line):
                path = match.group(1).rstrip(".")
                following = line[match.end() : match.end() + 1]
                if "*" in path or following in _TEMPLATE_NEXT or _PLACEHOLDER.search(path):
                    continue
                if path.endswith("/") and following and following not in " `'\")],;:|":
                    continue
                yield number, prefix + path


def _docstrings(path: Path) -> str:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    nodes = [tree, *(n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)))]
    return "\n".join(doc for doc in (ast.get_docstring(n, clean=False) for n in nodes) if doc)


def _markdown_cells(path: Path) -> str:
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    return "\n".join(
        "".join(c["source"]) if isinstance(c["source"], list) else c["source"]
        for c in cells
        if c["cell_type"] == "markdown"
    )


def _sources():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    notebooks = sorted(p for folder in ("notebooks", "solutions", "exercises") for p in (ROOT / folder).glob("*.ipynb"))
    code = sorted(p for folder in ("trikaya_lite", "tests", "benchmarks") for p in (ROOT / folder).rglob("*.py"))
    return (
        [(p, Path.read_text) for p in pages]
        + [(p, _markdown_cells) for p in notebooks]
        + [(p, _docstrings) for p in code if "mutants" not in p.parts]
    )


def _missing(text: str, where: str):
    """Every cited path of ``text`` that is neither in the repository nor in ``RUNTIME``, as 'where:line: path'."""
    return [
        f"{where}:{line}: {path}"
        for line, path in _cited(text)
        if path.rstrip("/") not in RUNTIME and not (ROOT / path).exists()
    ]


@pytest.mark.parametrize(
    "source,read", _sources(), ids=lambda x: str(x.relative_to(ROOT)) if isinstance(x, Path) else ""
)
def test_every_cited_path_exists(source, read):
    missing = _missing(read(source), str(source.relative_to(ROOT)))
    assert not missing, "these paths are cited but do not exist (line: path):\n" + "\n".join(missing)


def test_the_detector_finds_paths_and_skips_prose():
    """The rules of the module docstring, on text that holds each case."""
    text = (
        "see `docs/speed.md`, and [the page](docs/RESULTS.md). tests/test_x.py::test_y runs;\n"
        "agents/ddpg.py holds it; /tmp/docs/x.md and my_tests/y.py are not ours; runs/circ_full/log.csv neither.\n"
        "templates: OUT/seed_<k>/ and trikaya_lite/pretrained/results/**/*.json and notebooks/NN_name.ipynb.\n"
        "a sentence ending in docs/sweeps.md."
    )
    assert [p for _, p in _cited(text)] == [
        "docs/speed.md",
        "docs/RESULTS.md",
        "tests/test_x.py",
        "trikaya_lite/agents/ddpg.py",
        "docs/sweeps.md",
    ]
    assert _missing("`docs/no_such_page.md`", "x") == ["x:1: docs/no_such_page.md"]
    assert _missing("`docs/speed.md` and `tests/`", "x") == []


def test_every_runtime_exception_is_cited_and_absent():
    cited = {path.rstrip("/") for source, read in _sources() for _, path in _cited(read(source))}
    assert RUNTIME <= cited, f"RUNTIME lists paths nothing cites: {sorted(RUNTIME - cited)}"
    assert not [p for p in RUNTIME if (ROOT / p).exists()], "RUNTIME lists a path the repository has"


def test_ci_runs_the_readme_commands():
    """.ci/run installs and tests with exactly the README's quick-start commands (its lines marked '# README:')."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = "\n".join(re.findall(r"```bash\n(.*?)```", readme, flags=re.S))
    readme_commands = {line.split("#")[0].strip() for line in blocks.splitlines()}
    marked = [
        line.split("#")[0].strip() for line in (ROOT / ".ci" / "run").read_text().splitlines() if "# README:" in line
    ]
    assert marked, ".ci/run marks no line with '# README:'"
    assert set(marked) <= readme_commands, f".ci/run runs {marked}; the README's commands are {sorted(readme_commands)}"
