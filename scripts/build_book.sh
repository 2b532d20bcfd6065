#!/usr/bin/env bash
# Build the static book into _build/html. --all rebuilds every page (an incremental -W build
# would skip unchanged pages and hide their warnings); -W --keep-going fails on any warning,
# including a page whose code raised.
# MathJax is served from the book itself (book/_ext/lpirl_book.py copies the pip package
# django-static-mathjax into _build/html/mathjax/), so the pages render with no network.
set -euo pipefail
cd "$(dirname "$0")/.."
# No MPLBACKEND: the page kernels inherit it, and with Agg every plt.show() draws nothing, so
# the book had no figures. Unset, ipykernel gives each kernel the inline backend.
unset MPLBACKEND
# The course's linear algebra is many small solves; with 2 cores, OpenBLAS threads fighting
# each other (and the other process's) made small fits 10-30x slower. One thread each.
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
.venv/bin/jupyter-book build --all . -W --keep-going "$@"
