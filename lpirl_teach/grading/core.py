"""The pieces every assignment check shares: verdicts, questions, the registry.

A *question* names what the student defines (a function such as ``solve_lp_irl`` or a value such
as ``lambda_zero``), the hidden cases it is run on, and a *judge* that turns one case's input
and the student's output into a :class:`Verdict`. The judges check properties (shapes,
feasibility, optimality, identities) against the reference package, never the student's code,
so any correct formulation passes. The same judges serve the notebook's otter tests
(:func:`check`, in the student's kernel) and the batch grader (:mod:`lpirl_teach.grading.batch`,
which runs student code in a child process and judges its outputs in the parent).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

__all__ = [
    "ASSIGNMENTS",
    "PUBLIC_SEED",
    "Assignment",
    "Question",
    "Verdict",
    "as_array",
    "check",
    "get_question",
    "register",
]

#: The seed of the cases the notebooks' own tests use. The batch grader's default seed
#: (:data:`lpirl_teach.grading.batch.DEFAULT_HIDDEN_SEED`) is another one, so that the cases
#: a submission is graded on are not the ones a student could tune against.
PUBLIC_SEED = 0


@dataclass(frozen=True)
class Verdict:
    """The judgement of one test case.

    Attributes
    ----------
    passed : bool
    message : str
        For a failure: what is wrong and where to look, without the answer.
    mistake : str
        A short tag of the known mistake recognised ("wrong_inverse", "gamma_objective", ...),
        "" when passed, "other" when no known mistake matches.
    """

    passed: bool
    message: str = ""
    mistake: str = ""

    @staticmethod
    def ok() -> "Verdict":
        return Verdict(True)

    @staticmethod
    def fail(mistake: str, message: str) -> "Verdict":
        return Verdict(False, message, mistake)


@dataclass(frozen=True)
class Question:
    """One autograded question of an assignment.

    Attributes
    ----------
    name : str
        otter's question name ("q1", ...).
    symbol : str
        The name the student defines in the notebook.
    kind : {"function", "value"}
        A function called on each case's arguments, or a value judged once.
    arg_names : tuple of str
        The function's positional parameters, in the contract's order.
    make_cases : callable
        ``make_cases(seed) -> list[dict]``: the inputs of each case (arrays and floats).
    judge : callable
        ``judge(case, output) -> Verdict``.
    points_per_case : float
    """

    name: str
    symbol: str
    kind: str
    arg_names: tuple[str, ...]
    make_cases: Callable[[int], list[dict[str, Any]]]
    judge: Callable[[dict[str, Any], Any], Verdict]
    points_per_case: float = 1.0
    n_cases: int = 1

    def cases(self, seed: int) -> list[dict[str, Any]]:
        cases = self.make_cases(seed)
        if len(cases) != self.n_cases:
            raise RuntimeError(f"{self.name} made {len(cases)} cases, expected {self.n_cases}")
        return cases

    @property
    def points(self) -> float:
        return self.points_per_case * self.n_cases

    def call(self, student: Any, case: dict[str, Any]) -> Any:
        """Run the student's function (or take the value) on copies of the case's inputs."""
        if self.kind == "value":
            return student
        if not callable(student):
            raise TypeError(f"{self.symbol} must be a function, got {type(student).__name__}")
        # Only the arguments the case has: a case may leave out an optional one (its default
        # is then part of what is checked).
        args = [np.array(case[k], copy=True) if isinstance(case[k], np.ndarray) else case[k]
                for k in self.arg_names if k in case]
        return student(*args)


@dataclass(frozen=True)
class Assignment:
    """An assignment: its otter name (the notebook is ``<name>.ipynb``) and its questions."""

    name: str
    questions: tuple[Question, ...] = field(default=())

    @property
    def points(self) -> float:
        return float(sum(q.points for q in self.questions))


#: Every assignment, by name; filled by :func:`register` when the check modules are imported.
ASSIGNMENTS: dict[str, Assignment] = {}


def register(assignment: Assignment) -> Assignment:
    ASSIGNMENTS[assignment.name] = assignment
    return assignment


def get_question(assignment: str, question: str) -> Question:
    """The :class:`Question` ``question`` of ``assignment``, with a message naming the choices."""
    if assignment not in ASSIGNMENTS:
        raise KeyError(f"unknown assignment {assignment!r}; known: {sorted(ASSIGNMENTS)}")
    for q in ASSIGNMENTS[assignment].questions:
        if q.name == question:
            return q
    names = [q.name for q in ASSIGNMENTS[assignment].questions]
    raise KeyError(f"{assignment} has no question {question!r}; it has {names}")


def as_array(output: Any, shape: tuple[int, ...], what: str) -> tuple[np.ndarray | None, Verdict | None]:
    """Convert a student's output to a float array of ``shape``, or say why it is not one."""
    if output is None:
        return None, Verdict.fail(
            "none",
            f"{what} returned None. Does the function end with a return statement? If your "
            "solver reported a problem that is not optimal (infeasible or unbounded), its "
            "variables hold None: check every constraint, the bounds on R included.",
        )
    try:
        arr = np.asarray(output, dtype=np.float64)
    except (TypeError, ValueError):
        hint = " (a cvxpy Variable? return its .value)" if hasattr(output, "value") else ""
        return None, Verdict.fail(
            "type", f"{what} returned a {type(output).__name__}, not an array of numbers{hint}."
        )
    if arr.shape != shape:
        if arr.ndim == len(shape) and arr.shape == tuple(reversed(shape)) and len(shape) == 2:
            return None, Verdict.fail(
                "transposed",
                f"{what} returned shape {arr.shape}, expected {shape}: the axes are swapped.",
            )
        return None, Verdict.fail("shape", f"{what} returned shape {arr.shape}, expected {shape}.")
    if not np.all(np.isfinite(arr)):
        return None, Verdict.fail("nan", f"{what} returned NaN or inf values.")
    return arr, None


def check(assignment: str, question: str, student: Any, case: int | None = None, *,
          seed: int = PUBLIC_SEED) -> None:
    """Judge ``student`` (a function or a value) on a question's cases; raise if one fails.

    The otter tests of the exercise notebooks call this, one test case per hidden case, so
    that the points are given case by case and the message names the mistake.

    Parameters
    ----------
    assignment, question : str
        E.g. ``"hw2_finite_lp_irl"``, ``"q2"``.
    student : callable or value
        What the student defined.
    case : int, optional
        Judge only this case (all when omitted).
    seed : int
        Which set of cases.

    Raises
    ------
    AssertionError
        With the feedback of the first failing case.

    Examples
    --------
    >>> import lpirl_teach.grading
    >>> check("hw1_values", "q1", lambda P, R, gamma, policy: np.zeros(len(R)), case=0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    AssertionError: hw1_values q1, case 0: ...
    >>> check("hw1_values", "q1", lambda P, R, gamma, policy: np.zeros(len(R)), case=99)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: case must be a case index in 0..., got 99
    """
    q = get_question(assignment, question)
    cases = q.cases(seed)
    if case is not None and (isinstance(case, bool) or not isinstance(case, (int, np.integer))
                             or not 0 <= case < len(cases)):
        raise ValueError(f"case must be a case index in 0..{len(cases) - 1} of {assignment} {question}, got {case!r}")
    indices = range(len(cases)) if case is None else [case]
    for k in indices:
        try:
            output = q.call(student, cases[k])
        except Exception as exc:  # the student's code raised: that is feedback, not a crash
            raise AssertionError(
                f"{assignment} {question}, case {k}: {q.symbol} raised "
                f"{type(exc).__name__}: {exc}"
            ) from None
        verdict = q.judge(cases[k], output)
        if not verdict.passed:
            raise AssertionError(f"{assignment} {question}, case {k}: {verdict.message}")
