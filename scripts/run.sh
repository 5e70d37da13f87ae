#!/usr/bin/env bash
# The main job: set up .venv (scripts/setup_venv.sh), then run the walking simulation
# diagrams/walk.py with any arguments given here. Until the walk exists, it runs
# diagrams/robot_info.py (loads the robot, prints its mass, joints and H vs MultibodyPlant).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup_venv.sh"

main="$ROOT/diagrams/walk.py"
if [[ ! -f "$main" ]]; then
  main="$ROOT/diagrams/robot_info.py"
  if [[ ! -f "$main" ]]; then
    echo "[run] error: neither diagrams/walk.py nor diagrams/robot_info.py exists" >&2
    exit 1
  fi
  echo "[run] diagrams/walk.py does not exist yet; running diagrams/robot_info.py" >&2
fi
exec "$ROOT/.venv/bin/python" "$main" "$@"
