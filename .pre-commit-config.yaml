# pre-commit install   (once per clone; then every commit is checked like `make lint`)
# The hooks run the venv's pinned tools (requirements.txt), so they match CI exactly.
repos:
  - repo: local
    hooks:
      - id: black
        name: black
        entry: .venv/bin/black --check
        language: system
        types_or: [python]
      - id: ruff
        name: ruff
        entry: .venv/bin/ruff check
        language: system
        types_or: [python]
      - id: clang-format
        name: clang-format
        entry: .venv/bin/clang-format --dry-run -Werror
        language: system
        types_or: [c++]
