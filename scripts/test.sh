#!/usr/bin/env bash
# Set up (scripts/setup.sh) and run the whole test suite headless. Extra arguments go to pytest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
# Two cores: keep torch and BLAS from oversubscribing them.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}"
exec .venv/bin/python -m pytest "$@"
