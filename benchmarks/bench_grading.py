"""How long the batch grader takes per submission, and where the time goes.

    .venv/bin/python benchmarks/bench_grading.py [--copies N]

Grades N copies of the correct hw2 fixture (a class of N identical submissions) plus each
fixture once, into a temporary CSV, and prints a table: seconds per submission (wall, from the
CSV's ``seconds`` column), the cost of a resumed run (nothing to regrade), and the time of the
in-process judges alone (the reference LPs of the hidden cases, cached after the first use).
"""

from __future__ import annotations

import argparse
import csv
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from lpirl_teach.grading import get_question
from lpirl_teach.grading.batch import DEFAULT_HIDDEN_SEED, grade_folder
from lpirl_teach.irl.finite import lp_irl

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "submissions" / "hw2_finite_lp_irl"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--copies", type=int, default=5)
    args = parser.parse_args()

    q = get_question("hw2_finite_lp_irl", "q2")
    cases = q.cases(DEFAULT_HIDDEN_SEED)
    start = time.perf_counter()
    for case in cases:
        answer = lp_irl(case["P"], case["policy"], case["gamma"], l1_penalty=case["l1_penalty"],
                        r_max=case["r_max"]).reward
        assert q.judge(case, answer).passed
    judge_s = time.perf_counter() - start

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "subs"
        folder.mkdir()
        for i in range(args.copies):
            shutil.copy(FIXTURES / "correct_different.ipynb", folder / f"student_{i:03d}.ipynb")
        for p in FIXTURES.iterdir():
            if p.name != "hang.ipynb":   # its cost is the timeout, by design
                shutil.copy(p, folder / p.name)
        grades = Path(tmp) / "grades.csv"
        start = time.perf_counter()
        grade_folder(folder, "hw2_finite_lp_irl", grades, timeout=300, progress=False)
        total_s = time.perf_counter() - start
        start = time.perf_counter()
        grade_folder(folder, "hw2_finite_lp_irl", grades, timeout=300, progress=False)
        resume_s = time.perf_counter() - start
        with open(grades, newline="") as f:
            rows = list(csv.DictReader(f))

    per = [float(r["seconds"]) for r in rows if r["status"] in ("graded", "tampered", "crashed")]
    print(f"{'quantity':<48} {'value':>10}")
    print(f"{'submissions graded':<48} {len(rows):>10d}")
    print(f"{'total wall time, s':<48} {total_s:>10.1f}")
    print(f"{'per submission that ran, median s':<48} {statistics.median(per):>10.2f}")
    print(f"{'per submission that ran, max s':<48} {max(per):>10.2f}")
    print(f"{'resumed run (nothing to regrade), s':<48} {resume_s:>10.2f}")
    print(f"{'judging q2 in process (5 hidden cases), s':<48} {judge_s:>10.2f}")


if __name__ == "__main__":
    main()
