# The same checks as .ci/run, with the same pinned tools: `pip install pre-commit`, then
# `pre-commit install` once; `pre-commit run --all-files` runs them on the whole tree.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check stlreward tests benchmarks examples research
        language: system
        pass_filenames: false
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check stlreward tests benchmarks examples research
        language: system
        pass_filenames: false
        types: [python]
      - id: mypy
        name: mypy
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
