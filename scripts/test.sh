#!/usr/bin/env bash
# The test suite: set up .venv (scripts/setup_venv.sh), then run pytest on 2 workers
# (pytest-xdist). Extra arguments go to pytest, e.g.
#   bash scripts/test.sh -m "not slow"      # skip the long walking runs
#   bash scripts/test.sh -n 0 -k dynamics   # one process, a subset
# The exit code is pytest's (5 = no tests collected).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup_venv.sh"

cd "$ROOT"
exec "$ROOT/.venv/bin/python" -m pytest -n "${PYTEST_WORKERS:-2}" --dist worksteal \
  -ra --strict-markers --durations=10 "$@"
