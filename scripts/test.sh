#!/usr/bin/env bash
# Set up .venv if needed, lint, and run the test suite (slow tests excluded; add -m slow for them)
# on one pytest-xdist worker per core (P2P_TEST_WORKERS=N for N; 0: in this process), each test
# file on one worker (its module fixtures built once). Extra arguments go to pytest.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$P2P_ROOT"
ruff check .
python -m pytest -n "${P2P_TEST_WORKERS:-auto}" --dist loadfile "$@"
