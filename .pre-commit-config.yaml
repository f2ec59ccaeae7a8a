# pre-commit hooks: the venv's own linters (bash tools/setup-venv installs them with the `test`
# extra), so nothing is fetched. `pre-commit install` once, then every commit runs them on its
# files; `pre-commit run --all-files` runs them on the tree.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check (ruff.toml)
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: flake8
        name: flake8 with the Jazzy plug-ins (test/lint/flake8.ini)
        entry: .venv/bin/python -m flake8 --config test/lint/flake8.ini
        language: system
        types: [python]
        # the files of test/lint/test_flake8.py (test/lint/scope.py)
        files: ^(setup\.py|launch/|thymio_adapt/|test/|examples/)
