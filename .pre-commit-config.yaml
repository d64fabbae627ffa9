# Local hooks only: they run the project's own venv (`make venv` creates it), so nothing
# is downloaded. Same commands as `make lint`.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: .venv/bin/ruff check solver server gh_client tests bench docs
        language: system
        types: [python]
        pass_filenames: false
      - id: mypy
        name: mypy
        entry: .venv/bin/mypy solver server
        language: system
        types: [python]
        pass_filenames: false
