# The same gates as .ci/run (scripts/lint.sh), on the tools the lint extra pins in .venv:
#   .venv/bin/pip install pre-commit && .venv/bin/pre-commit install
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (core, app)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: import-contract
        name: import contract (core never imports app, Qt or pyvista)
        entry: .venv/bin/lint-imports
        language: system
        pass_filenames: false
        types: [python]
