"""Plausible wrong implementations ("mutants") of every graded exercise.

Each module maps a checker's name to the mutants it must reject; ``ALL`` merges them. A mutant is a
mistake a student could really make (its docstring says which); ``tests/test_course_checks.py``
asserts that every checker rejects every one of its mutants with an ``AssertionError`` that
names the input, what was expected and what came back.
"""
from . import m01_returns_bellman, m02_ddpg, m03_constraints, m04_atacom, m05_pruning

ALL: dict[str, list] = {}
for _module in (m01_returns_bellman, m02_ddpg, m03_constraints, m04_atacom, m05_pruning):
    for _name, _mutants in _module.MUTANTS.items():
        ALL.setdefault(_name, []).extend(_mutants)
