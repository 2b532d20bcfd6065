#!/usr/bin/env bash
# The README's first command: set up .venv with the pinned stack, then build the book.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build_book.sh "$@"
