#!/usr/bin/env bash
# Rewrite scripts/constraints.txt from the installed .venv (after a deliberate upgrade).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
{
    echo "# Versions pick2place's committed results were computed with (pip freeze of scripts/setup.sh's"
    echo "# .venv, $(date -u +%F); torch is pinned by P2P_TORCH_SPEC). setup.sh installs within these, so"
    echo "# every session gets the same libraries; regenerate with scripts/freeze_constraints.sh."
    "$root/.venv/bin/python" -m pip freeze --disable-pip-version-check | grep -v '^-e \|^pick2place\|^torch=='
} > "$root/scripts/constraints.txt.new"
mv "$root/scripts/constraints.txt.new" "$root/scripts/constraints.txt"
