# pip install pre-commit && pre-commit install: these run on every commit, on the staged files.
# Local hooks on purpose: they call the ruff that environment.txt pins (the same as CI) and the course's own
# commands, and need nothing from the network.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check (pyproject.toml's rules)
        entry: ruff check --force-exclude
        language: system
        types_or: [python, jupyter]
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, jupyter]
      - id: notebook-outputs
        name: notebooks committed without outputs
        entry: python -m trikaya_lite.course clean
        language: system
        files: ^(notebooks|solutions|exercises)/.*\.ipynb$
      - id: exercises-up-to-date
        name: exercises/ generated from solutions/
        entry: python -m trikaya_lite.course build --check
        language: system
        pass_filenames: false
        files: ^(solutions|exercises)/.*\.ipynb$
