"""`pytest --nbval-lax exercises/NN_name.ipynb` reports each failed exercise as `course grade` does.

Loads the grading plugin (`trikaya_lite.course._grade_plugin`): a failed graded cell shows its exercise, the
one-line `why:` and the checker's message instead of nbval's traceback, and the run ends with the exercise table.
The grade itself is `python -m trikaya_lite.course grade NOTEBOOK` (docs/course.md).
"""

PLUGIN = "trikaya_lite.course._grade_plugin"


def pytest_configure(config):
    if not config.pluginmanager.has_plugin(PLUGIN):
        config.pluginmanager.import_plugin(PLUGIN)
