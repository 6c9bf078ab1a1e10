#!/usr/bin/env bash
# Build the wheel, install it in a fresh venv outside the checkout and explore a shape with it:
# the installed program must find its models (package data) with no checkout beside it.
# Usage: scripts/check_wheel.sh [WORKDIR]   (default: a new temporary folder, removed after)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
work="${1:-$(mktemp -d)}"
[ $# -ge 1 ] || trap 'rm -rf "$work"' EXIT
mkdir -p "$work"
pip=(--disable-pip-version-check -q)

echo "check_wheel: building the wheel"
# setuptools stages files in build/ and never prunes it: a stale copy must not reach the wheel
rm -rf "$root/build"
"$root/.venv/bin/python" -m pip wheel "${pip[@]}" --no-deps --no-build-isolation "$root" -w "$work/dist" >/dev/null
rm -rf "$root/build"
wheel="$(ls "$work"/dist/clipxplore-*.whl)"
"$root/.venv/bin/python" - "$wheel" "$root" <<'PY'
import sys, zipfile
from pathlib import Path
names = set(zipfile.ZipFile(sys.argv[1]).namelist())
root = Path(sys.argv[2])
# every shipped model file and every data file core reads must travel in the wheel
need = [p.relative_to(root).as_posix() for pattern in ("resources/**/*.safetensors", "resources/**/*.json", "core/**/*.json")
        for p in sorted(root.glob(pattern))]
missing = [n for n in need if n not in names]
if not need or missing:
    sys.exit(f"check_wheel: the wheel lacks {missing or 'the models'}")
print(f"check_wheel: {len(names)} files, the {len(need)} model and data files included")
PY
echo "check_wheel: installing it in a fresh venv"
python3 -m venv "$work/venv"
# torch first and pinned (the CPU build); the rest from the wheel's own requirements. With uv
# (scripts/setup.sh puts it in .venv) in seconds, beside the tests; else pip, as a user would.
# shellcheck source=scripts/install_helpers.sh
source "$root/scripts/install_helpers.sh"
uv="$root/.venv/bin/uv"
local_wheel_links
if [ -x "$uv" ] && "$uv" pip install -q --python "$work/venv/bin/python" "${links[@]}" "torch==2.13.0+cpu" \
    && "$uv" pip install -q --python "$work/venv/bin/python" "$wheel"; then
    :
else
    quiet "$work/venv/bin/python" -m pip install "${pip[@]}" torch==2.13.0
    quiet "$work/venv/bin/python" -m pip install "${pip[@]}" "$wheel"
fi

echo "check_wheel: clipxplore explore from the installed wheel"
cd "$work"
out="$work/out"
OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}" "$work/venv/bin/clipxplore" explore --category chair --shape seed:1 --attribute armrests --out "$out"
located="$("$work/venv/bin/python" -c "import core, core.resources; print(core.__file__, core.resources.RESOURCES)")"
case "$located" in
    "$root"*) echo "check_wheel: the installed package resolved to the checkout ($located)" >&2; exit 1 ;;
esac
for f in summary.json result.obj; do
    [ -s "$out/$f" ] || { echo "check_wheel: $out/$f is missing" >&2; exit 1; }
done
echo "check_wheel: ok ($located)"
