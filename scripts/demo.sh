#!/usr/bin/env bash
# The main job on a small default: set up .venv if needed, generate a small dataset, show it.
# Extra arguments go to p2p-gen (see: .venv/bin/p2p-gen --help).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$P2P_ROOT"
out="datasets/demo-primitives"
p2p-gen --task primitives --n 2 --out "$out" --overwrite "$@"
p2p-data info "$out"
