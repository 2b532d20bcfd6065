#!/usr/bin/env bash
# Create (or reuse) the virtual environment at .venv and install the pinned stack.
# Idempotent: re-running after no change to pyproject.toml or constraints.txt is a no-op.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    echo "[setup] creating .venv with $($PYTHON --version)"
    "$PYTHON" -m venv .venv
fi

stamp=.venv/.lpirl_teach-installed
want=$(cat pyproject.toml constraints.txt | sha256sum | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    echo "[setup] .venv is up to date"
else
    echo "[setup] installing the pinned stack into .venv"
    .venv/bin/python -m pip install --quiet --upgrade "pip==26.3"
    .venv/bin/python -m pip install --quiet -c constraints.txt -e ".[all]"
    echo "$want" > "$stamp"
fi

# A Jupyter kernel named after the project, so notebooks and the book run in this venv.
if [ ! -d .venv/share/jupyter/kernels/python3 ]; then
    .venv/bin/python -m ipykernel install --sys-prefix --name python3 >/dev/null
fi
