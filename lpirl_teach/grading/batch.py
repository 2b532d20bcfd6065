"""Grade a folder of submissions into one CSV: ``python -m lpirl_teach.grading grade``.

Each submission runs in a child process (:mod:`lpirl_teach.grading._child`) in its own
temporary directory, with a hard wall-clock timeout (the whole process group is killed), a
memory cap (``RLIMIT_AS``) and a CPU-time cap. The child only runs the student's cells and
saves the outputs of the student's functions on the hidden cases; the parent judges them with
its own copy of the checks and is the only writer of the grade file. So a submission that
edits the notebook's tests, patches ``grader.check`` or ``lpirl_teach.grading``, or writes to
the grade file gains nothing: the tests come from the package, and the grade file is rewritten
from the parent's rows after every submission (a change to it is reported as tampering).

Nothing is lost: every file in the folder gets a row, whatever it is (a crashing, hanging,
empty, renamed or non-notebook file gets its reason), and the CSV is rewritten atomically after
each submission. A re-run skips the files whose SHA-256 is already in the CSV.

Limits of the sandbox: the child runs as the same user, so it could read or write files
elsewhere on the machine; run the grader as a dedicated user (or in a container) for
untrusted code beyond a class.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import re
import resource
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lpirl_teach.grading.core import ASSIGNMENTS, Assignment, Verdict

__all__ = ["DEFAULT_HIDDEN_SEED", "GradeRow", "extract_code_cells", "grade_folder", "grade_submission"]

#: The seed of the grading cases; instructors may choose their own (``--seed``).
DEFAULT_HIDDEN_SEED = 20000

#: The only environment variables the child inherits (the interpreter and locale need them).
_PASSED_ENV = ("PATH", "LANG", "LC_ALL", "LC_CTYPE", "PYTHONPATH", "VIRTUAL_ENV", "SYSTEMROOT")

FIXED_COLUMNS = ["file", "sha256", "status", "total", "max_total", "seconds", "reason"]


@dataclass
class GradeRow:
    """One submission's row of the CSV."""

    file: str
    sha256: str
    status: str                       # graded | timeout | crashed | invalid | empty | tampered
    points: dict[str, float]
    max_total: float
    seconds: float
    reason: str

    @property
    def total(self) -> float:
        return round(float(sum(self.points.values())), 6)

    def as_dict(self, assignment: Assignment) -> dict[str, Any]:
        row = {"file": self.file, "sha256": self.sha256, "status": self.status,
               "total": self.total, "max_total": self.max_total,
               "seconds": round(self.seconds, 2), "reason": self.reason}
        for q in assignment.questions:
            row[q.name] = round(self.points.get(q.name, 0.0), 6)
        return row


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def extract_code_cells(path: Path) -> tuple[list[str] | None, str]:
    """The code cells of a notebook (or of the first notebook in a zip), or why there are none.

    Returns ``(cells, note)``; ``cells`` is None when the file is not a usable notebook and
    ``note`` says why (it may also carry a remark on a usable file, e.g. its name).
    """
    data = path.read_bytes()
    if not data.strip():
        return None, "empty file"
    note = ""
    if zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as zf:
            names = [n for n in zf.namelist() if n.endswith(".ipynb") and not n.startswith("__MACOSX")]
            if not names:
                return None, "zip file without a notebook inside"
            data = zf.read(names[0])
            note = f"graded {names[0]} from the zip"
    try:
        nb = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        return None, f"not a Jupyter notebook (not JSON: {str(exc)[:80]})"
    if not isinstance(nb, dict) or not isinstance(nb.get("cells"), list):
        return None, "not a Jupyter notebook (no list of cells)"
    cells = []
    for cell in nb["cells"]:
        if isinstance(cell, dict) and cell.get("cell_type") == "code":
            source = cell.get("source", "")
            cells.append("".join(source) if isinstance(source, list) else str(source))
    if path.suffix != ".ipynb" and not note:
        note = f"file name {path.name!r} does not end in .ipynb; graded as a notebook"
    return cells, note


#: The reference package's answers to the questions. A submission may import lpirl_teach (the
#: notebooks do, for GridWorld and policy_iteration), so calling one of these is flagged in the
#: reason column for the instructor to look at, not penalised automatically.
REFERENCE_ANSWERS = ("lp_irl", "finite_lp_problem", "margin_matrices", "irl_margins", "policy_evaluation",
                     "q_values", "lp_irl_large", "solve_penalised_lp", "gaussian_rbf", "penalty",
                     "lambda_zero_threshold", "lpirl_teach.grading")


def _reference_uses(cells: list[str]) -> list[str]:
    """The reference answers a submission imports from lpirl_teach (by name, in its code)."""
    imports = "\n".join(line for cell in cells for line in cell.splitlines()
                        if "lpirl_teach" in line and "import" in line)
    used = [name for name in REFERENCE_ANSWERS
            if re.search(rf"\b{re.escape(name)}\b", imports)]
    if re.search(r"^\s*import lpirl_teach\b|from lpirl_teach import \*", imports, flags=re.M):
        code = "\n".join(cells)
        used += [name for name in REFERENCE_ANSWERS if re.search(rf"\.{re.escape(name)}\s*\(", code)]
    return sorted(set(used))


def _limits(memory_mb: int, cpu_seconds: int):
    def apply() -> None:
        os.setsid()  # its own process group, so that a timeout kills its children too
        mem = memory_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (mem, mem))
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_seconds, cpu_seconds + 5))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    return apply


def _judge_records(assignment: Assignment, seed: int, workdir: Path,
                   records: list[dict]) -> tuple[dict[str, float], list[str]]:
    """Points per question and feedback lines, from the child's records (judged here)."""
    points = {q.name: 0.0 for q in assignment.questions}
    notes: list[str] = []
    by_case = {(r["question"], r["case"]): r for r in records if "case" in r}
    missing = {r["question"]: r["missing"] for r in records if "missing" in r}
    for q in assignment.questions:
        if q.name in missing:
            notes.append(f"{q.name}: {missing[q.name]} is not defined")
            continue
        cases = q.cases(seed)
        failures: dict[str, tuple[str, list[int]]] = {}   # tag -> (first message, cases)

        def fail(tag: str, k: int, message: str) -> None:
            failures.setdefault(tag, (message, []))[1].append(k)

        for k, case in enumerate(cases):
            r = by_case.get((q.name, k))
            if r is None:
                fail("not run", k, "")
                continue
            if "error" in r:
                fail("raised", k, f"{q.symbol} raised {r['error']}")
                continue
            if r.get("none"):
                output = None
            elif "type" in r:
                hint = " (a cvxpy Variable? return its .value)" if r.get("has_value") else ""
                fail("type", k, f"{q.symbol} returned a {r['type']}, not numbers{hint}")
                continue
            else:
                arr = np.load(workdir / r["file"], allow_pickle=False)
                output = arr if arr.ndim else float(arr)
            verdict: Verdict = q.judge(case, output)
            if verdict.passed:
                points[q.name] += q.points_per_case
            else:
                fail(verdict.mistake, k, verdict.message)
        if failures:
            # One line per kind of failure: its cases, and the message of the first of them.
            parts = []
            for tag, (message, ks) in failures.items():
                which = f"case{'s' if len(ks) > 1 else ''} {', '.join(map(str, ks))}"
                parts.append(f"{which} [{tag}]" + (f": {message}" if message else ""))
            notes.append(f"{q.name} ({points[q.name]:g}/{q.points:g}): " + " | ".join(parts))
    return points, notes


def grade_submission(path: Path, assignment: Assignment, *, seed: int = DEFAULT_HIDDEN_SEED,
                     timeout: float = 120.0, memory_mb: int = 3072,
                     python: str = sys.executable) -> GradeRow:
    """Grade one submission file; never raises for anything the submission does."""
    path = Path(path)
    sha = _sha256(path)
    start = time.perf_counter()
    zero = {q.name: 0.0 for q in assignment.questions}
    cells, note = extract_code_cells(path)
    if cells is None:
        status = "empty" if note == "empty file" else "invalid"
        return GradeRow(path.name, sha, status, zero, assignment.points, 0.0, note)
    with tempfile.TemporaryDirectory(prefix="lpirl-grade-") as tmp:
        workdir = Path(tmp)
        (workdir / "cells.json").write_text(json.dumps(cells))
        # A minimal environment: the student's code sees no tokens or paths of the grader's.
        env = {k: os.environ[k] for k in _PASSED_ENV if k in os.environ}
        env.update(MPLBACKEND="Agg", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
                   MKL_NUM_THREADS="1", PYTHONDONTWRITEBYTECODE="1", HOME=tmp, TMPDIR=tmp)
        with open(workdir / "stdout.txt", "wb") as so, open(workdir / "stderr.txt", "wb") as se:
            proc = subprocess.Popen(
                [python, "-m", "lpirl_teach.grading._child", tmp, assignment.name, str(seed)],
                cwd=tmp, env=env, stdin=subprocess.DEVNULL, stdout=so, stderr=se,
                preexec_fn=_limits(memory_mb, int(timeout) + 5),
            )
            timed_out = False
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                timed_out = True
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait()
        records = []
        results = workdir / "results.jsonl"
        if results.exists():
            for line in results.read_text(errors="replace").splitlines():
                try:
                    records.append(json.loads(line))
                except json.JSONDecodeError:
                    pass  # a line cut by the kill
        points, notes = _judge_records(assignment, seed, workdir, records)
        cell_errors = [f"cell {r['cell']} raised {r['error']}" for r in records if "cell" in r]
        done = any(r.get("done") for r in records)
        if timed_out:
            status = "timeout"
            notes.insert(0, f"timed out after {timeout:g} s; graded the calls that had finished")
        elif not done or proc.returncode != 0:
            status = "crashed"
            tail = (workdir / "stderr.txt").read_text(errors="replace").strip().splitlines()[-1:]
            why = f"exit code {proc.returncode}" + (f" ({tail[0][:150]})" if tail else "")
            if proc.returncode is not None and proc.returncode < 0:
                why += f", killed by signal {-proc.returncode}"
            notes.insert(0, f"the grading process crashed: {why}; graded the calls that had finished")
        else:
            status = "graded"
        if any(r.get("memory") for r in records) or any("MemoryError" in e for e in cell_errors):
            notes.insert(0, f"ran out of memory (cap {memory_mb} MB)")
        uses = _reference_uses(cells)
        if uses:
            notes.append("uses the reference package's " + ", ".join(uses) + ": check by hand")
        if note:
            notes.insert(0, note)
        notes.extend(cell_errors[:5])
    return GradeRow(path.name, sha, status, points, assignment.points,
                    time.perf_counter() - start, "; ".join(notes))


def _read_csv(csv_path: Path) -> dict[str, dict[str, str]]:
    if not csv_path.exists():
        return {}
    with open(csv_path, newline="") as f:
        return {row["file"]: row for row in csv.DictReader(f)}


def _write_csv(csv_path: Path, assignment: Assignment, rows: dict[str, dict[str, Any]]) -> bytes:
    columns = FIXED_COLUMNS[:3] + [q.name for q in assignment.questions] + FIXED_COLUMNS[3:]
    tmp = csv_path.with_name(csv_path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for name in sorted(rows):
            writer.writerow(rows[name])
    os.replace(tmp, csv_path)
    return csv_path.read_bytes()


def _submissions(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith("."))


def grade_folder(folder: str | os.PathLike, assignment: str, csv_path: str | os.PathLike, *,
                 seed: int = DEFAULT_HIDDEN_SEED, timeout: float = 120.0, memory_mb: int = 3072,
                 progress: bool = True) -> list[dict[str, Any]]:
    """Grade every file in ``folder`` into ``csv_path``; resume from the rows already there.

    Parameters
    ----------
    folder : path
        The submissions, one file each (``.ipynb``, or a zip holding one).
    assignment : str
        E.g. ``"hw2_finite_lp_irl"``.
    csv_path : path
        The grade file: one row per submission with the points of each question, the total,
        and the reason for anything not graded. Rows whose file and SHA-256 match are kept.
    seed : int
        The hidden cases' seed.
    timeout : float
        Hard wall-clock seconds per submission.
    memory_mb : int
        Address-space cap of each child process.

    Returns
    -------
    list of dict
        The rows of the CSV, in file order.
    """
    from tqdm import tqdm

    if assignment not in ASSIGNMENTS:
        raise KeyError(f"unknown assignment {assignment!r}; known: {sorted(ASSIGNMENTS)}")
    spec = ASSIGNMENTS[assignment]
    folder, csv_path = Path(folder), Path(csv_path).resolve()
    if not folder.is_dir():
        raise NotADirectoryError(f"folder must be a directory of submissions, got {str(folder)!r}")
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    rows = _read_csv(csv_path)
    files = [p for p in _submissions(folder) if p.resolve() != csv_path]
    todo = [p for p in files if rows.get(p.name, {}).get("sha256") != _sha256(p)]
    written = _write_csv(csv_path, spec, rows)
    bar = tqdm(total=len(files), initial=len(files) - len(todo), desc=f"grading {assignment}",
               unit="sub", file=sys.stderr, disable=not progress)
    for path in todo:
        row = grade_submission(path, spec, seed=seed, timeout=timeout, memory_mb=memory_mb)
        if not csv_path.exists() or csv_path.read_bytes() != written:
            row.reason = ("tampering: the grade file was modified while this submission ran; "
                          "the change was discarded" + ("; " + row.reason if row.reason else ""))
            row.status = "tampered"
        rows[path.name] = row.as_dict(spec)
        written = _write_csv(csv_path, spec, rows)
        bar.update(1)
    bar.close()
    return [rows[p.name] for p in files]
