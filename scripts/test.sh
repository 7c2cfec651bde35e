#!/usr/bin/env bash
# Set up .venv if needed, lint, and run the test suite (slow tests excluded; add -m slow for them).
# Extra arguments go to pytest.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$P2P_ROOT"
ruff check .
python -m pytest "$@"
