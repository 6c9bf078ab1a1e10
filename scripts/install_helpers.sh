# Sourced by scripts/setup.sh and scripts/check_wheel.sh: how both install packages here.

# pip's note on each missing mirror folder, filtered out; a failed install is reported by the
# import check that follows it
quiet() { "$@" 2>&1 | grep -v "^WARNING: Location" || true; }

# --find-links for the folders of local wheels this machine has (torch's CPU build lies in one):
# pip reads them from its own configuration, uv only when told. Sets the array ``links``.
local_wheel_links() {
    links=()
    for d in ${PIP_FIND_LINKS:-} /opt/wheels; do [ -d "$d" ] && links+=(--find-links "$d"); done
    return 0
}
