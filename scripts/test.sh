#!/usr/bin/env bash
# Run every test: package unit tests and doctests, notebooks (nbval), graders, and the book
# build with its offline rendering check. Works on a fresh clone: it sets up .venv first.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MPLBACKEND=Agg
# pytest exits 5 when it collects nothing; that is a failure for us, not a pass.
.venv/bin/python -m pytest "$@"
