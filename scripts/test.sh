#!/usr/bin/env bash
# Set up (scripts/setup.sh), then with no arguments the whole check CI runs: the lint gates
# (scripts/lint.sh), the wheel installed outside the checkout (scripts/check_wheel.sh, in the
# background while the tests run: it is mostly unpacking) and the whole test suite headless,
# one pytest worker per core (pytest-xdist), each with one torch thread: on 2 cores that took
# the suite from 805 s to 361 s (one process with 2 threads spent most of its time waiting on
# Qt, subprocesses and single-threaded numpy). With arguments, only pytest on them (e.g. one
# test file), in one process.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
# Two cores: keep torch and BLAS from oversubscribing them.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}"
if [ $# -gt 0 ]; then
    exec .venv/bin/python -m pytest --strict-markers "$@"
fi

scripts/lint.sh
logs="$(mktemp -d)"
trap 'rm -rf "$logs"' EXIT
OMP_NUM_THREADS=1 scripts/check_wheel.sh > "$logs/wheel.log" 2>&1 &
wheel_pid=$!
set +e
workers="${PYTEST_WORKERS:-auto}"
OMP_NUM_THREADS=1 .venv/bin/python -m pytest --strict-markers -n "$workers" --durations=15 2>&1 | tee "$logs/pytest.log"
tests_rc=${PIPESTATUS[0]}
wait "$wheel_pid"
wheel_rc=$?
set -e
cat "$logs/wheel.log"
[ "$wheel_rc" -eq 0 ] || echo "test: the wheel check failed (exit $wheel_rc)" >&2
# pytest's closing line last, so that it is the run's verdict on the tests
tail -n 1 "$logs/pytest.log"
[ "$tests_rc" -eq 0 ] && [ "$wheel_rc" -eq 0 ]
