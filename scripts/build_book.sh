#!/usr/bin/env bash
# Build the static book into _build/html. --all rebuilds every page (an incremental -W build
# would skip unchanged pages and hide their warnings); -W --keep-going fails on any warning,
# including a page whose code raised.
set -euo pipefail
cd "$(dirname "$0")/.."
export MPLBACKEND=Agg
.venv/bin/jupyter-book build --all . -W --keep-going "$@"
