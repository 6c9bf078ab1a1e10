#!/usr/bin/env bash
# The gates every change passes before the tests: lint, format, types, the import contract.
# Tools come from the `lint` extra (scripts/setup.sh installs it). Run from anywhere.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bin=.venv/bin
echo "lint: ruff check";        "$bin/ruff" check --no-cache .
echo "lint: ruff format";       "$bin/ruff" format --no-cache --check .
echo "lint: mypy core app";     "$bin/mypy" --no-incremental
echo "lint: import contract";   "$bin/lint-imports" --no-cache
