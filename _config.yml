# Jupyter Book 1.x configuration; the book root is the repository root.
title: "Imitation learning and inverse RL by linear programming"
author: "The lpirl-teach authors"
copyright: "2026"
only_build_toc_files: true
exclude_patterns:
  - _build
  - .venv
  - exercises
  - benchmarks
  - tests
  - README.md
  - "**.ipynb_checkpoints"

execute:
  execute_notebooks: cache
  timeout: 600
  allow_errors: false
  exclude_patterns: []

parse:
  myst_enable_extensions:
    - amsmath
    - colon_fence
    - deflist
    - dollarmath
    - substitution

bibtex_bibfiles:
  - book/references.bib

sphinx:
  extra_extensions:
    - sphinx_proof
    - sphinx_exercise
  config:
    bibtex_reference_style: author_year
    math_numfig: true
    numfig: true
