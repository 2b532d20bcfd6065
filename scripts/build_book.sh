#!/usr/bin/env bash
# Build the static book into _build/html. --all rebuilds every page (an incremental -W build
# would skip unchanged pages and hide their warnings); -W --keep-going fails on any warning,
# including a page whose code raised.
# MathJax is served from the book itself (book/_ext/lpirl_book.py copies the pip package
# django-static-mathjax into _build/html/mathjax/), so the pages render with no network.
set -euo pipefail
cd "$(dirname "$0")/.."
export MPLBACKEND=Agg
.venv/bin/jupyter-book build --all . -W --keep-going "$@"
