#!/usr/bin/env bash
# Create .venv and install everything pick2place needs, idempotently.
#
# Sourced by scripts/demo.sh and scripts/test.sh; safe to run on its own. A second run only
# compares a stamp (a hash of pyproject.toml, this file and the torch pin) and returns at once.
#   P2P_PYTHON      interpreter to build the venv from (default: python3, must be >= 3.10)
#   P2P_TORCH_SPEC  the torch requirement installed first (default: torch==2.13.0, the CPU wheel
#                   this machine kind has on disk; set e.g. "torch==2.5.1" for a CUDA machine)
#   P2P_CONSTRAINTS pip constraints for everything else (default: scripts/constraints.txt, the
#                   versions the committed results were made with, when P2P_TORCH_SPEC is the
#                   default; none with another torch, whose own pins may differ; "" for none)
set -euo pipefail

P2P_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
P2P_VENV="$P2P_ROOT/.venv"
P2P_PY="${P2P_PYTHON:-python3}"
P2P_TORCH_SPEC="${P2P_TORCH_SPEC:-torch==2.13.0}"
if [ "$P2P_TORCH_SPEC" = "torch==2.13.0" ]; then
    P2P_CONSTRAINTS="${P2P_CONSTRAINTS-$P2P_ROOT/scripts/constraints.txt}"
else
    P2P_CONSTRAINTS="${P2P_CONSTRAINTS-}"
fi

setup_die() {
    echo "setup: error: $*" >&2
    exit 1
}

setup_libusb() {
    # open3d links against libusb-1.0; without it 'import open3d' fails.
    if ldconfig -p 2>/dev/null | grep -q 'libusb-1\.0\.so\.0'; then
        return 0
    fi
    local sudo=""
    if [ "$(id -u)" != 0 ]; then
        command -v sudo >/dev/null 2>&1 && sudo="sudo -n" || sudo="none"
    fi
    if [ "$sudo" = none ] || ! command -v apt-get >/dev/null 2>&1; then
        setup_die "open3d needs the system library libusb-1.0-0, which is missing, and it cannot \
be installed from here (needs root and apt-get). Install it (Debian/Ubuntu: \
'sudo apt-get install libusb-1.0-0') and run this again."
    fi
    echo "setup: installing the system library libusb-1.0-0 (needed by open3d) with apt-get"
    $sudo apt-get update -qq >/dev/null \
        || setup_die "'apt-get update' failed; libusb-1.0-0 (needed by open3d) cannot be installed"
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq libusb-1.0-0 >/dev/null \
        || setup_die "'apt-get install libusb-1.0-0' failed; open3d cannot be imported without it"
}

setup_stamp() {
    cat "$P2P_ROOT/pyproject.toml" "$P2P_ROOT/scripts/setup.sh" ${P2P_CONSTRAINTS:+"$P2P_CONSTRAINTS"} \
        | sha256sum | cut -d' ' -f1 | sed "s|\$| $P2P_TORCH_SPEC|"
}

setup_venv() {
    local stamp_file="$P2P_VENV/.p2p-setup-stamp"
    local stamp
    stamp="$(setup_stamp)"
    if [ -x "$P2P_VENV/bin/python" ] && [ -f "$stamp_file" ] && [ "$(cat "$stamp_file")" = "$stamp" ]; then
        return 0
    fi
    command -v "$P2P_PY" >/dev/null 2>&1 || setup_die "no '$P2P_PY' on PATH; install Python >= 3.10"
    "$P2P_PY" -c 'import sys; sys.exit(sys.version_info < (3, 10))' \
        || setup_die "$("$P2P_PY" --version 2>&1) is too old; pick2place needs Python >= 3.10"
    echo "setup: creating $P2P_VENV and installing pick2place (first run: about 2 minutes)"
    [ -x "$P2P_VENV/bin/python" ] || "$P2P_PY" -m venv "$P2P_VENV" \
        || setup_die "could not create a virtual environment (Debian: apt-get install python3-venv)"
    local pip=("$P2P_VENV/bin/python" -m pip install --quiet --disable-pip-version-check)
    # torch first and pinned: an unpinned torch pulls a multi-GB CUDA build.
    "${pip[@]}" "$P2P_TORCH_SPEC" || setup_die "could not install $P2P_TORCH_SPEC"
    local within=()
    if [ -n "$P2P_CONSTRAINTS" ]; then
        [ -f "$P2P_CONSTRAINTS" ] || setup_die "no constraints file $P2P_CONSTRAINTS (set P2P_CONSTRAINTS=\"\" for none)"
        within=(-c "$P2P_CONSTRAINTS")
    fi
    "${pip[@]}" "${within[@]}" -e "$P2P_ROOT[dev]" \
        || setup_die "could not install pick2place and its dependencies"
    "$P2P_VENV/bin/python" -c "import open3d, pybullet, torch, zarr" \
        || setup_die "the installed packages do not import; see the error above"
    echo "$stamp" >"$stamp_file"
    echo "setup: done"
}

setup_libusb
setup_venv
export PATH="$P2P_VENV/bin:$PATH"
