#!/usr/bin/env bash
# The main job on a small default: set up .venv if needed, generate a small shelf dataset with
# every core, verify it and print its summary. Extra arguments go to p2p-gen (see:
# .venv/bin/p2p-gen --help), e.g. `bash scripts/demo.sh --n 20`.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$P2P_ROOT"
out="datasets/demo-shelf"
p2p-gen --task shelf --n 4 --out "$out" --overwrite "$@"
p2p-data verify "$out"
p2p-data info "$out"
