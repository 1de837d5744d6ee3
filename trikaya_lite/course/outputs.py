"""What a lecture's executed outputs must not show a student: warnings, ``nan`` and machine paths.

A headless run of a lecture (nbval in test mode, ``benchmarks/notebook_times.py`` in classroom mode)
produces the outputs a student sees. :func:`output_problems` lists, for the outputs of one cell, every
stream written to stderr, every line naming a ``...Warning``, every ``nan`` shown as a value and every
absolute path of the machine that ran it (a home, ``/tmp``, ``/work``, ``/usr``, ... or the repository's
own folder); :func:`notebook_problems` does so for every code cell of an executed notebook. The root
``conftest.py`` fails a lecture's nbval cell that has any.
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["notebook_problems", "output_problems"]

_WARNING = re.compile(r"\b\w*Warning\b\s*:")
_NAN = re.compile(r"(?<![\w.'\"`])[-+]?nan(?![\w'\"`(])", re.IGNORECASE)
_ROOTS = ("home", "work", "root", "tmp", "usr", "opt", "Users", "var", "mnt", "srv", "private", "scratch")
_PATH = re.compile(r"(?<![\w.~:/])/(?:" + "|".join(_ROOTS) + r")/[^\s'\"`),;]+")
_REPOSITORY = str(Path(__file__).resolve().parents[2])
_TEXT_TYPES = ("text/plain", "text/markdown", "text/html")
# an embedded image or video (an animation's frames, its mp4): base64 that may spell "nan" or "/tmp/" by chance
_DATA_URI = re.compile(r"data:[\w/+.-]+;base64,[A-Za-z0-9+/=\\\s]*")


def _texts(output) -> list[tuple[str, str]]:
    """(where, text) of one output: a stream's text, or the text forms of a display or result."""
    kind = output.get("output_type")
    if kind == "stream":
        text = output.get("text", "")
        return [(f"stream {output.get('name')}", "".join(text) if isinstance(text, list) else text)]
    data = output.get("data", {})
    found = []
    for mime in _TEXT_TYPES:
        if mime in data:
            text = data[mime]
            text = "".join(text) if isinstance(text, list) else text
            found.append((mime, _DATA_URI.sub("data:", text)))
    return found


def _line(text: str, start: int) -> str:
    begin = text.rfind("\n", 0, start) + 1
    end = text.find("\n", start)
    return " ".join(text[begin : end if end >= 0 else None].split())[:160]


def output_problems(outputs) -> list[str]:
    """Every warning, stderr stream, ``nan`` value and absolute machine path in one cell's outputs."""
    problems = []
    for output in outputs:
        if output.get("output_type") == "stream" and output.get("name") == "stderr":
            text = output.get("text", "")
            problems.append("stderr: " + _line("".join(text) if isinstance(text, list) else text, 0))
            continue
        for where, text in _texts(output):
            for pattern, what in ((_WARNING, "a warning"), (_NAN, "nan"), (_PATH, "an absolute path")):
                for match in pattern.finditer(text):
                    problems.append(f"{what} in {where}: {_line(text, match.start())}")
                    break
            if _REPOSITORY in text and not _PATH.search(text):
                problems.append(f"an absolute path in {where}: {_line(text, text.index(_REPOSITORY))}")
    return problems


def notebook_problems(nb) -> list[str]:
    """:func:`output_problems` of every code cell of an executed notebook, each prefixed with the cell's index and id."""
    return [
        f"cell {index} ({cell.get('id')}): {problem}"
        for index, cell in enumerate(nb.cells)
        if cell.cell_type == "code"
        for problem in output_problems(cell.get("outputs", []))
    ]
