# pre-commit install  (then ruff and mypy run on every commit, as .ci/run runs them)
# Both hooks run the tools of the environment you installed with `pip install -e '.[test]'`
# (language: system), so the versions and the configuration are pyproject.toml's.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy ([tool.mypy] files)
        entry: mypy
        language: system
        pass_filenames: false
        types_or: [python, pyi]
