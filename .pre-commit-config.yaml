# pre-commit hooks: ruff (lint, with fixes), ruff format and the import contract.
# Local hooks that call the tools installed by `pip install -e ".[all]"` (the `test` extra), so
# pre-commit needs no network: activate the virtual environment (or put .venv/bin on PATH), then
#   pre-commit install          # once: run the hooks on every `git commit`
#   pre-commit run --all-files  # by hand, on the whole tree
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check --fix
        entry: ruff check --fix --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: import-linter
        name: import contract (lint-imports)
        entry: lint-imports
        language: system
        pass_filenames: false
        files: ^(src/|pyproject\.toml$)
