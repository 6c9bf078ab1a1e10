#!/usr/bin/env bash
# Set up (scripts/setup.sh), then with no arguments the whole check CI runs: the lint gates
# (scripts/lint.sh), the wheel installed outside the checkout (scripts/check_wheel.sh) and the
# whole test suite headless. With arguments, only pytest on them (e.g. one test file).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
# Two cores: keep torch and BLAS from oversubscribing them.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}"
if [ $# -eq 0 ]; then
    scripts/lint.sh
    scripts/check_wheel.sh
fi
exec .venv/bin/python -m pytest --strict-markers "$@"
