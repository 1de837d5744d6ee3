"""Plausible wrong implementations ("mutants") of every graded exercise.

Each module maps a checker's name to the mutants it must reject; ``ALL`` merges them. A mutant is a
mistake a student could really make (its docstring says which); ``tests/test_course_checks.py``
asserts that every checker rejects every one of its mutants with an ``AssertionError`` that
names the input, what was expected and what came back.
"""

import importlib
import pkgutil

# every mNN_*.py module of this folder, in notebook order (importing one also makes it ``mutants.mNN_...``),
# so a new notebook's mutants need no edit here
_NAMES = sorted(
    info.name for info in pkgutil.iter_modules(__path__) if info.name[:1] == "m" and info.name[1:3].isdigit()
)
_MODULES = [importlib.import_module(f"{__name__}.{name}") for name in _NAMES]

ALL: dict[str, list] = {}
for _module in _MODULES:
    for _name, _mutants in _module.MUTANTS.items():
        ALL.setdefault(_name, []).extend(_mutants)
