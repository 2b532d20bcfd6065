"""The labs in notebooks/: every notebook runs, one is compared output by output, and the
committed files carry outputs only where the strict comparison needs them.

nbval runs in a child pytest process (its own kernel per notebook; this process's pytest
options do not apply to it). Every cell runs, the live widget cells included (they are tagged
``skip-execution`` only for the book build), so the explorers must work headless.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
#: Compared with strict ``--nbval`` against its stored outputs (rounded numbers, no banners).
STRICT = ROOT / "notebooks" / "02_reward_recovery_explorer.ipynb"
LAB_COUNT = 5


def _run_nbval(mode: str, paths: list[Path]) -> subprocess.CompletedProcess:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    command = [
        sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", mode, "--nbval-current-env",
        "--nbval-cell-timeout=300", "-o", "addopts=", *map(str, paths),
    ]
    return subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)


def test_there_are_five_labs_and_each_is_in_the_book():
    assert len(NOTEBOOKS) == LAB_COUNT, [p.name for p in NOTEBOOKS]
    toc = (ROOT / "_toc.yml").read_text()
    for path in NOTEBOOKS:
        assert f"notebooks/{path.stem}" in toc, f"{path.name} is not in _toc.yml"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_lab_structure(path: Path):
    """A hidden first cell silences HiGHS; the notebook imports from lpirl_teach.widgets and
    defines nothing; the live widget cell is skipped by the book build."""
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    first = code[0]
    assert "silence_highs_banner()" in first.source
    assert "remove-cell" in first.metadata.get("tags", [])
    assert any("from lpirl_teach.widgets import" in c.source for c in code)
    assert not any(line.lstrip().startswith(("def ", "class ")) for c in code for line in c.source.splitlines())
    live = [c for c in code if ".show()" in c.source]
    assert live and all("skip-execution" in c.metadata.get("tags", []) for c in live)
    assert len(code) <= 8, "a lab is a handful of cells"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_outputs_are_stripped_except_in_the_strict_notebook(path: Path):
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    with_outputs = [c for c in code if c.outputs]
    if path == STRICT:
        assert with_outputs, "the strict nbval notebook must store its outputs"
        for cell in with_outputs:
            for out in cell.outputs:
                # stable text only: images and widget views are not compared and not stored
                assert set(out.get("data", {})) <= {"text/plain"}, cell.source
                assert "Running HiGHS" not in str(out) and "Copyright (c)" not in str(out)
    else:
        assert not with_outputs, f"{path.name}: commit it with outputs stripped"
        assert all(c.execution_count is None for c in code)


def test_every_notebook_runs_nbval_lax():
    result = _run_nbval("--nbval-lax", NOTEBOOKS)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]


def test_strict_notebook_matches_its_stored_outputs():
    result = _run_nbval("--nbval", [STRICT])
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    assert " passed" in result.stdout
