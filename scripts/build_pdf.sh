#!/usr/bin/env bash
# Print the whole book to _build/pdf/lpirl-teach.pdf, offline (scripts/build_pdf.py says how):
# headless Chromium prints the HTML build, with MathJax-typeset math and the executed figures.
# Builds the HTML first when _build/html is missing (pass --rebuild to always rebuild it).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/debian_tool.sh
ensure_debian_tool chromium chromium "to print the book" || exit 1
if [ "${1:-}" = "--rebuild" ] || [ ! -f _build/html/index.html ]; then
    bash scripts/build_book.sh
fi
.venv/bin/python scripts/build_pdf.py
