#!/usr/bin/env bash
# Create (or reuse) the project's virtual environment in .venv and install biped_drake into it,
# editable, with the `test` extra. Idempotent: when .venv already holds an install made from
# the current pyproject.toml (a stamp file records its hash), it returns in well under a second.
#
#   bash scripts/setup_venv.sh            # normally called by scripts/run.sh and scripts/test.sh
#   PYTHON=/path/to/python3.12 bash scripts/setup_venv.sh   # choose the interpreter
#   BIPED_DRAKE_REINSTALL=1 bash scripts/setup_venv.sh      # force a reinstall
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
VPY="$VENV/bin/python"
STAMP="$VENV/.biped_drake_setup.stamp"

log() { echo "[setup] $*" >&2; }

export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1

# An interpreter is usable if it runs and is Python >= 3.10 (pyproject's requires-python).
usable() { "$1" -c 'import sys, venv; sys.exit(sys.version_info < (3, 10))' >/dev/null 2>&1; }

pick_python() {
  local cand
  if [[ -n "${PYTHON:-}" ]] && ! usable "$PYTHON"; then
    log "error: PYTHON=$PYTHON is not a runnable Python >= 3.10 with the venv module"
    return 1
  fi
  for cand in ${PYTHON:-} python3.11 python3 python; do
    if command -v "$cand" >/dev/null 2>&1 && usable "$cand"; then
      echo "$cand"
      return 0
    fi
  done
  return 1
}

# What the stamp must match: pyproject.toml's content, the venv's Python, the checkout's path
# (an editable install points at it).
want_stamp() {
  local hash
  hash="$(sha256sum "$ROOT/pyproject.toml" | cut -d' ' -f1)"
  echo "$hash $("$VPY" -c 'import platform; print(platform.python_version())') $ROOT"
}

if [[ -x "$VPY" ]] && ! usable "$VPY"; then
  log "existing $VENV is broken or too old; recreating it"
  rm -rf "$VENV"
fi

if [[ ! -x "$VPY" ]]; then
  if ! PY="$(pick_python)"; then
    [[ -n "${PYTHON:-}" ]] || log "error: no Python >= 3.10 with venv found" \
      "(tried python3.11, python3, python). Install Python 3.11 or set PYTHON=/path/to/python."
    exit 1
  fi
  log "creating $VENV with $PY ($("$PY" -c 'import sys; print(sys.version.split()[0])'))"
  "$PY" -m venv "$VENV"
fi

if [[ -z "${BIPED_DRAKE_REINSTALL:-}" && -f "$STAMP" && "$(cat "$STAMP")" == "$(want_stamp)" ]] \
  && "$VPY" -c 'import importlib.metadata as m, importlib.util as u, sys
m.version("biped_drake"); sys.exit(u.find_spec("pydrake") is None)' >/dev/null 2>&1; then
  exit 0  # up to date
fi

log "installing biped_drake (editable, with the test extra) into $VENV"
log "first time: this downloads drake and friends from PyPI (a minute or two)"
rm -f "$STAMP"
"$VPY" -m pip install --quiet --upgrade pip
# setuptools in the venv itself: tests build a wheel without build isolation (offline).
"$VPY" -m pip install --quiet --upgrade "setuptools>=77"
"$VPY" -m pip install --quiet -e "${ROOT}[test]"
# Compile the numba kernels now (cached in biped_drake/__pycache__), so the first walk's
# timed loop does not include the compile time (about a minute once; then milliseconds).
log "compiling the numba kernels (once per install)"
"$VPY" -m biped_drake.precompile
want_stamp >"$STAMP"
log "done: $("$VPY" -c 'import importlib.metadata as m
print(", ".join(f"{d} {m.version(d)}" for d in ("biped_drake", "drake", "numpy", "pytest", "ruff")))')"
