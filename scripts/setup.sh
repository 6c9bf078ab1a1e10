#!/usr/bin/env bash
# Set up everything CLIPXPlore needs on a fresh machine: system packages, .venv, the project.
# Idempotent: a second run only checks. Run from anywhere; the venv lives at the repo root.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

# System packages: a virtual X server for the 3D viewport in headless runs, and the
# xcb/GL libraries Qt's xcb platform plugin and VTK load at run time; libxtst6 lets the
# crash-recovery test send X input to the app it runs as a separate process.
apt_pkgs=(xvfb xauth libxcb-icccm4 libxcb-keysyms1 libxcb-image0 libxcb-render-util0
          libxcb-xinerama0 libxcb-cursor0 libxkbcommon-x11-0 libgl1 libegl1 libglib2.0-0
          libfontconfig1 libdbus-1-3 libxtst6)
missing=()
for p in "${apt_pkgs[@]}"; do
    dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing system packages: ${missing[*]}"
    sudo_cmd=""
    [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
    $sudo_cmd apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}" >/dev/null
fi

python_bin="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
    echo "setup: creating .venv"
    "$python_bin" -m venv .venv
fi
# shellcheck source=scripts/install_helpers.sh
source scripts/install_helpers.sh
pip=(.venv/bin/python -m pip --disable-pip-version-check -q)
torch_ok() { .venv/bin/python -c "import torch, sys; sys.exit(torch.__version__.split('+')[0] != '2.13.0')" 2>/dev/null; }
# uv installs the same pins as pip in seconds (pip took 3 minutes here, mostly unpacking and
# compiling); pip is the fallback (or CLIPX_SETUP_PIP=1). uv does not look in this machine's
# folder of local wheels by itself, so torch's CPU build is named exactly and the folder given.
uv=()
if [ -z "${CLIPX_SETUP_PIP:-}" ]; then
    [ -x .venv/bin/uv ] || quiet "${pip[@]}" install uv
    [ -x .venv/bin/uv ] && uv=(.venv/bin/uv pip install -q --python .venv/bin/python)
fi
# torch first and pinned: on these machines 2.13.0 is a local CPU build; an unpinned
# torch would pull a multi-GB CUDA build.
if ! torch_ok; then
    echo "setup: installing torch==2.13.0 (CPU)"
    local_wheel_links
    if [ ${#uv[@]} -eq 0 ] || ! "${uv[@]}" "${links[@]}" "torch==2.13.0+cpu"; then
        quiet "${pip[@]}" install torch==2.13.0
    fi
    torch_ok || { echo "setup: torch 2.13.0 did not install; see the messages above" >&2; exit 1; }
fi
echo "setup: installing clipxplore and its dependencies"
if [ ${#uv[@]} -eq 0 ] || ! "${uv[@]}" -e ".[test,lint]"; then
    quiet "${pip[@]}" install -e ".[test,lint]"
fi
.venv/bin/python -c "import core, app, torch, PySide6, pyvista, cv2, skimage, trimesh" \
    || { echo "setup: the environment does not import; see the messages above" >&2; exit 1; }
echo "setup: ready (.venv)"
