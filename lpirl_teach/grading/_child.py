"""The child process of the batch grader: run one submission's code, save its outputs.

Run as ``python -m lpirl_teach.grading._child WORKDIR ASSIGNMENT SEED`` with WORKDIR holding
``cells.json`` (the submission's code cells, extracted by the parent). It writes, one per line
of ``WORKDIR/results.jsonl`` as soon as each is known, the outcome of every cell and of every
(question, case) call, and each output array as a ``.npy`` file (no pickle). It judges
nothing: the parent does, with its own copy of the checks, so a submission that patches
``lpirl_teach.grading`` or otter changes nothing that counts.
"""

from __future__ import annotations

import json
import os
import sys
import traceback
import types


def _fake_otter() -> types.ModuleType:
    """An ``otter`` module whose checks and export do nothing: the parent grades."""

    class Notebook:
        def __init__(self, *args, **kwargs):
            pass

        def check(self, *args, **kwargs):
            return None

        def check_all(self, *args, **kwargs):
            return None

        def export(self, *args, **kwargs):
            return None

    module = types.ModuleType("otter")
    module.Notebook = Notebook
    return module


def _strip_magics(source: str) -> str:
    # IPython magics and shell escapes are not Python; a plain interpreter skips them.
    return "\n".join("" if line.lstrip().startswith(("%", "!")) else line
                     for line in source.splitlines())


def main(workdir: str, assignment_name: str, seed: int) -> int:
    import numpy as np

    # The cases and the question list come from the package *before* any student code runs.
    from lpirl_teach.grading import ASSIGNMENTS

    assignment = ASSIGNMENTS[assignment_name]
    plan = [(q, q.cases(seed)) for q in assignment.questions]
    out = open(os.path.join(workdir, "results.jsonl"), "a", buffering=1)
    write = lambda record: out.write(json.dumps(record) + "\n")
    save = np.save
    with open(os.path.join(workdir, "cells.json")) as f:
        cells = json.load(f)

    sys.modules["otter"] = _fake_otter()
    namespace: dict = {"__name__": "__main__"}
    for i, source in enumerate(cells):
        try:
            exec(compile(_strip_magics(source), f"<cell {i}>", "exec"), namespace)
        except BaseException as exc:  # noqa: BLE001 - a student's SystemExit is a failed cell too
            write({"cell": i, "error": f"{type(exc).__name__}: {exc}"[:300]})

    for q, cases in plan:
        if q.symbol not in namespace:
            write({"question": q.name, "missing": q.symbol})
            continue
        student = namespace[q.symbol]
        for k, case in enumerate(cases):
            record = {"question": q.name, "case": k}
            try:
                value = q.call(student, case)
                if value is None:
                    record["none"] = True
                else:
                    try:
                        arr = np.asarray(value, dtype=np.float64)
                    except (TypeError, ValueError):
                        record["type"] = type(value).__name__
                        record["has_value"] = hasattr(value, "value")
                    else:
                        path = os.path.join(workdir, f"out_{q.name}_{k}.npy")
                        save(path, arr, allow_pickle=False)
                        record["file"] = os.path.basename(path)
            except BaseException as exc:  # noqa: BLE001
                record["error"] = f"{type(exc).__name__}: {exc}"[:300]
                if isinstance(exc, MemoryError):
                    record["memory"] = True
            write(record)
    write({"done": True})
    out.close()
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1], sys.argv[2], int(sys.argv[3])))
    except SystemExit:
        raise
    except BaseException:
        traceback.print_exc()
        sys.exit(3)
