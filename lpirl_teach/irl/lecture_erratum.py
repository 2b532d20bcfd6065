"""The lecture's erratum in finite LP-IRL, kept as code so that it can be shown failing.

The lecture notes write the value of the expert's policy as V^pi = (I - gamma P_a)^{-1} R with
the whole transition matrix P_a of *one* action (their eq. (14), used again in (17), (18) and
(25)-(27)). The correct matrix is the policy's own P_pi, whose row s is row s of P_{pi(s)}
(eq. (policy-evaluation) of ``book/02_rl_review.md``; Ng & Russell 2000, section 3, where P_pi
is written P_{a1} after renaming the actions so that pi(s) = a1). The two agree only when the
expert takes the same action in every state.

:func:`erratum_lp_irl` solves the lecture's LP as written, with one action's matrix inside the
inverse:

    maximise    sum_s min_{a != pi(s)} [(P_pi - P_a)(I - gamma P_b)^{-1} R]_s - lambda ||R||_1
    subject to  (P_pi - P_a)(I - gamma P_b)^{-1} R >= 0   for every a, rows a != pi(s)
                |R_s| <= R_max,

where b is the ``action`` whose matrix replaces P_pi. It then checks the answer with the
correct margins (:func:`lpirl_teach.irl.finite.irl_margins`): on the 5 x 5 grid world the
expert is, in general, *not* optimal under the "recovered" reward. The book's errata chapter and
the graders reuse it to show, and to recognise, this mistake.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from numbers import Integral

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lpirl_teach.irl.finite import LPSolveError, _min_other_margins, _other_action_mask, _prepare, irl_margins
from lpirl_teach.mdp import policy_transition_matrix

__all__ = ["ErratumResult", "erratum_lp_irl", "erratum_margin_matrices"]


@dataclass(frozen=True)
class ErratumResult:
    """The answer of :func:`erratum_lp_irl`.

    Attributes
    ----------
    reward : ndarray, shape (S,)
        The reward the erroneous LP returns.
    objective : float
        The erroneous LP's optimal value (what it believes it achieved).
    believed_margins : ndarray, shape (A, S)
        [(P_pi - P_a)(I - gamma P_b)^{-1} R]_s: the margins the erroneous LP constrains to be
        >= 0 (zero where a = pi(s)).
    margins : ndarray, shape (A, S)
        The true margins [(P_pi - P_a) V^pi]_s of the expert under ``reward``, with
        V^pi = (I - gamma P_pi)^{-1} R.
    min_margins : ndarray, shape (S,)
        min over a != pi(s) of ``margins[:, s]``.
    action : int
        b, the action whose matrix replaced P_pi.
    status : str
    l1_penalty, r_max : float
    solve_time : float
        Seconds spent building and solving the LP.
    """

    reward: NDArray[np.float64]
    objective: float
    believed_margins: NDArray[np.float64]
    margins: NDArray[np.float64]
    min_margins: NDArray[np.float64]
    action: int
    status: str
    l1_penalty: float
    r_max: float
    solve_time: float

    @property
    def expert_is_optimal(self) -> bool:
        """Whether pi is really optimal under ``reward`` (every true margin >= -1e-7)."""
        return bool(np.all(self.margins >= -1e-7))

    @property
    def believed_optimal(self) -> bool:
        """Whether the erroneous margins are all >= -1e-7 (true by construction of the LP)."""
        return bool(np.all(self.believed_margins >= -1e-7))


def _check_action(action: object, n_actions: int) -> int:
    if isinstance(action, bool) or not isinstance(action, Integral):
        raise TypeError(f"action must be an integer action index, got {type(action).__name__}")
    if not 0 <= int(action) < n_actions:
        raise ValueError(f"action must be in 0..{n_actions - 1}, got {action!r}")
    return int(action)


def erratum_margin_matrices(P, policy: ArrayLike, gamma: float | None = None, *, action: int) -> NDArray[np.float64]:
    """The lecture's G[a] = (P_pi - P_a)(I - gamma P_b)^{-1}, rows where a = pi(s) zeroed.

    The correct matrices (:func:`lpirl_teach.irl.finite.margin_matrices`) have P_pi inside the
    inverse; here it is the whole matrix P_b of ``action`` b, as in the lecture's eq. (17).

    Examples
    --------
    With a policy that takes ``action`` everywhere the erratum is harmless:

    >>> from lpirl_teach.irl.finite import margin_matrices
    >>> P = np.array([np.eye(2), [[0.0, 1.0], [1.0, 0.0]]])
    >>> bool(np.allclose(erratum_margin_matrices(P, [1, 1], 0.5, action=1),
    ...                  margin_matrices(P, [1, 1], 0.5)))
    True
    >>> bool(np.allclose(erratum_margin_matrices(P, [1, 0], 0.5, action=1),
    ...                  margin_matrices(P, [1, 0], 0.5)))
    False
    """
    mdp, policy, _, _ = _prepare(P, policy, gamma, 0.0, 1.0)
    b = _check_action(action, mdp.n_actions)
    P_dense = mdp.dense_P()
    S = mdp.n_states
    P_pi = policy_transition_matrix(P_dense, policy)
    wrong_inverse = np.linalg.inv(np.eye(S) - mdp.gamma * P_dense[b])
    G = (P_pi[None, :, :] - P_dense) @ wrong_inverse
    G[~_other_action_mask(policy, mdp.n_actions)] = 0.0
    return G


def erratum_lp_irl(
    P,
    policy: ArrayLike,
    gamma: float | None = None,
    *,
    action: int,
    l1_penalty: float = 0.0,
    r_max: float = 1.0,
) -> ErratumResult:
    """Solve the lecture's finite LP-IRL with one action's matrix in the inverse, then check it.

    The LP of the lecture's eq. (18) with constraints (27), i.e. eq. (lp-irl-finite) of
    ``book/04_lp_irl_finite.md`` (Ng & Russell 2000, section 3) with (I - gamma P_pi)^{-1}
    replaced by (I - gamma P_b)^{-1}, b = ``action``. Variables x = [R, t, u] (length S each):
    maximise sum(t) - lambda sum(u) with t_s <= believed margin(a, s) and believed
    margin >= 0 for a != pi(s), -u <= R <= u, |R| <= r_max. Solved by HiGHS (named: cvxpy's
    and scipy's defaults differ) through :func:`scipy.optimize.linprog`; dense, for the small
    grids of teaching.

    Parameters
    ----------
    P : ndarray, shape (A, S, S), or FiniteMDP
    policy : array_like of int, shape (S,)
        The expert's policy.
    gamma : float, optional when P is a FiniteMDP
    action : int
        b, the action whose whole matrix P_b the lecture's formula uses.
    l1_penalty : float
        lambda >= 0 (paper convention, no factor gamma on the margins).
    r_max : float
        The bound R_max >= 0 on |R_s|.

    Returns
    -------
    ErratumResult
        ``expert_is_optimal`` is checked with the correct P_pi.

    Examples
    --------
    On the 5 x 5 grid world the erroneous LP is satisfied by its own (wrong) margins, while
    the expert's policy is not optimal under the reward it returns:

    >>> from lpirl_teach import GridWorld, policy_iteration
    >>> world = GridWorld(n=5)
    >>> expert = policy_iteration(world.mdp).policy
    >>> wrong = erratum_lp_irl(world.mdp, expert, action=0)
    >>> wrong.believed_optimal, wrong.expert_is_optimal
    (True, False)
    """
    from scipy.optimize import linprog

    mdp, policy, l1_penalty, r_max = _prepare(P, policy, gamma, l1_penalty, r_max)
    b = _check_action(action, mdp.n_actions)
    start = time.perf_counter()
    S, A = mdp.n_states, mdp.n_actions
    G = erratum_margin_matrices(mdp, policy, action=b)
    constrained = _other_action_mask(policy, A)

    blocks, I = [], np.eye(S)
    for a in range(A):
        rows = np.flatnonzero(constrained[a])
        if rows.size == 0:
            continue
        k = rows.size
        bound_t = np.zeros((k, 3 * S))
        bound_t[:, :S] = -G[a][rows]
        bound_t[np.arange(k), S + rows] = 1.0  # t_s - margin <= 0
        nonneg = np.zeros((k, 3 * S))
        nonneg[:, :S] = -G[a][rows]  # -margin <= 0
        blocks += [bound_t, nonneg]
    zero = np.zeros((S, S))
    blocks += [np.hstack([I, zero, -I]), np.hstack([-I, zero, -I])]  # |R| <= u
    A_ub = np.vstack(blocks)
    c = np.concatenate([np.zeros(S), -np.ones(S), np.full(S, l1_penalty)])
    bounds = [(-r_max, r_max)] * S + [(None, None)] * S + [(0.0, None)] * S
    solution = linprog(c, A_ub=A_ub, b_ub=np.zeros(A_ub.shape[0]), bounds=bounds, method="highs")
    if solution.status != 0:
        raise LPSolveError(f"HiGHS failed on the erratum LP: {solution.message}")
    elapsed = time.perf_counter() - start

    reward = np.clip(solution.x[:S], -r_max, r_max)
    believed = G @ reward
    margins = irl_margins(mdp, policy, reward)
    return ErratumResult(
        reward=reward,
        objective=float(-solution.fun),
        believed_margins=believed,
        margins=margins,
        min_margins=_min_other_margins(margins, policy),
        action=b,
        status=str(solution.message),
        l1_penalty=l1_penalty,
        r_max=r_max,
        solve_time=elapsed,
    )
