"""Planning in a known finite MDP: policy evaluation, Q-values, value and policy iteration.

The equations are those of the chapter "Reinforcement learning review"
(``book/02_rl_review.md``), in matrix form with a state reward R:

* policy evaluation, eq. (bellman-v): V^pi = R + gamma P_pi V^pi, solved as the linear system
  (I - gamma P_pi) V^pi = R (never by forming the inverse);
* Q-values, eq. (bellman-q): Q(a) = R + gamma P_a V, one row per action;
* value iteration, eq. (value-iteration): V_{k+1} = max_a [R + gamma P_a V_k], stopped when
  ||V_{k+1} - V_k||_inf < tol (1 - gamma) / (2 gamma), which bounds the error of the greedy
  policy's value by ``tol`` (Puterman 1994, Theorem 6.3.1);
* policy iteration (Howard): evaluate exactly, improve greedily, stop when stable.

Sparse transition matrices (see :class:`~lpirl_teach.mdp.FiniteMDP`) are solved with sparse LU.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from lpirl_teach.mdp import FiniteMDP, check_nonnegative, validate_reward

__all__ = [
    "PlanningResult",
    "greedy_policy",
    "optimal_actions",
    "policy_evaluation",
    "policy_iteration",
    "q_values",
    "value_iteration",
]


@dataclass(frozen=True)
class PlanningResult:
    """The answer of a planning algorithm.

    Attributes
    ----------
    V : ndarray, shape (S,)
        The value of ``policy`` (policy iteration: exact; value iteration: the last iterate).
    policy : ndarray of int, shape (S,)
        A greedy (optimal) policy. Value iteration breaks ties towards the lowest action
        index; policy iteration keeps its current action when it is tied with the best
        (starting from ``policy0``, action 0 everywhere by default), so where actions tie
        the two may return different, equally optimal, policies.
    n_iter : int
        Iterations used.
    history : tuple of ndarray
        Value iteration: the iterates V_0, V_1, ... (kept only when asked for); policy
        iteration: the successive policies.
    """

    V: NDArray[np.float64]
    policy: NDArray[np.int_]
    n_iter: int
    history: tuple = ()


def _reward(mdp: FiniteMDP, R: ArrayLike | None) -> NDArray[np.float64]:
    return mdp.R if R is None else validate_reward(R, mdp.n_states)


def _solve_bellman(mdp: FiniteMDP, P_pi, R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Solve (I - gamma P_pi) V = R."""
    S = mdp.n_states
    if sp.issparse(P_pi):
        A = sp.identity(S, format="csc") - mdp.gamma * sp.csc_matrix(P_pi)
        return np.asarray(spla.spsolve(A, R), dtype=np.float64)
    return np.linalg.solve(np.eye(S) - mdp.gamma * P_pi, R)


def policy_evaluation(
    mdp: FiniteMDP, policy: ArrayLike, R: ArrayLike | None = None
) -> NDArray[np.float64]:
    """V^pi, the value of a deterministic policy: the solution of (I - gamma P_pi) V = R.

    Implements eq. (policy-evaluation) of ``book/02_rl_review.md``. P_pi is the policy's own
    transition matrix (row s from P_{pi(s)}), not the matrix of one action: the lecture's
    eq. (14) writes P_a, which is wrong unless pi takes a everywhere.

    Parameters
    ----------
    mdp : FiniteMDP
    policy : array_like of int, shape (S,)
        The action taken in each state.
    R : array_like, shape (S,), optional
        A reward to evaluate under instead of ``mdp.R``.

    Returns
    -------
    V : ndarray, shape (S,)

    Examples
    --------
    A two-state chain that always moves to state 1, where the reward is 1:
    V(1) = 1 / (1 - gamma) and V(0) = gamma V(1).

    >>> mdp = FiniteMDP([[[0.0, 1.0], [0.0, 1.0]]], R=[0.0, 1.0], gamma=0.5)
    >>> policy_evaluation(mdp, [0, 0])
    array([1., 2.])
    """
    policy = mdp.check_policy(policy)
    return _solve_bellman(mdp, mdp.policy_transitions(policy), _reward(mdp, R))


def q_values(mdp: FiniteMDP, V: ArrayLike, R: ArrayLike | None = None) -> NDArray[np.float64]:
    """Q(a, s) = R(s) + gamma sum_s' P_a(s, s') V(s'), eq. (bellman-q) of the RL review.

    Parameters
    ----------
    mdp : FiniteMDP
    V : array_like, shape (S,)
        State values (for Q^pi pass V^pi).
    R : array_like, shape (S,), optional
        Reward instead of ``mdp.R``.

    Returns
    -------
    Q : ndarray, shape (A, S)
        ``Q[a]`` is the vector of Q(s, a) over states, as in the lecture's eq. (11).

    Examples
    --------
    >>> mdp = FiniteMDP([np.eye(2), [[0.0, 1.0], [1.0, 0.0]]], R=[0.0, 1.0], gamma=0.5)
    >>> q_values(mdp, [0.0, 2.0])
    array([[0., 2.],
           [1., 1.]])
    """
    V = validate_reward(V, mdp.n_states, name="V")
    R = _reward(mdp, R)
    return np.stack([R + mdp.gamma * (mdp.P[a] @ V) for a in range(mdp.n_actions)])


def greedy_policy(mdp: FiniteMDP, V: ArrayLike, R: ArrayLike | None = None) -> NDArray[np.int_]:
    """The greedy policy argmax_a Q(a, s), ties broken towards the lowest action index.

    Greedy with respect to V* it is optimal (eq. (bellman-optimality) of the RL review).

    >>> mdp = FiniteMDP([np.eye(2), [[0.0, 1.0], [1.0, 0.0]]], R=[0.0, 1.0], gamma=0.5)
    >>> greedy_policy(mdp, [1.0, 2.0])
    array([1, 0])
    """
    return np.argmax(q_values(mdp, V, R), axis=0)


def optimal_actions(
    mdp: FiniteMDP,
    V: ArrayLike | None = None,
    *,
    R: ArrayLike | None = None,
    tol: float = 1e-8,
) -> NDArray[np.bool_]:
    """The actions whose Q-value is within ``tol`` of the best, per state.

    Ties are common in the grid world (two moves towards a corner can be equally good), so
    "the" optimal policy is often a set of policies; use this to compare policies fairly.

    Parameters
    ----------
    mdp : FiniteMDP
    V : array_like, shape (S,), optional
        The optimal values; computed by policy iteration when omitted.
    R : array_like, shape (S,), optional
        Reward instead of ``mdp.R``.
    tol : float
        Absolute tolerance on Q-values.

    Returns
    -------
    mask : ndarray of bool, shape (S, A)
        ``mask[s, a]`` is True when ``a`` is optimal in ``s``.

    Examples
    --------
    >>> mdp = FiniteMDP([np.eye(2), np.eye(2)], R=[0.0, 1.0], gamma=0.5)
    >>> optimal_actions(mdp)   # both actions do the same thing: all tied
    array([[ True,  True],
           [ True,  True]])
    """
    tol = check_nonnegative("tol", tol)
    if V is None:
        V = policy_iteration(mdp, R=R).V
    Q = q_values(mdp, V, R)
    return (Q >= Q.max(axis=0, keepdims=True) - tol).T


def value_iteration(
    mdp: FiniteMDP,
    *,
    R: ArrayLike | None = None,
    tol: float = 1e-10,
    max_iter: int = 100_000,
    V0: ArrayLike | None = None,
    keep_history: bool = False,
) -> PlanningResult:
    """Value iteration, V_{k+1} = max_a [R + gamma P_a V_k] (eq. (value-iteration)).

    Stops when ||V_{k+1} - V_k||_inf < tol (1 - gamma) / (2 gamma), so that the greedy policy
    of the result is ``tol``-optimal.

    Parameters
    ----------
    mdp : FiniteMDP
    R : array_like, shape (S,), optional
        Reward instead of ``mdp.R``.
    tol : float
        Target accuracy of the greedy policy's value.
    max_iter : int
        Give up (with a ``RuntimeError``) after this many sweeps.
    V0 : array_like, shape (S,), optional
        Start values (zeros by default).
    keep_history : bool
        Keep every iterate in ``history`` (for animations).

    Examples
    --------
    >>> mdp = FiniteMDP([np.eye(2), [[0.0, 1.0], [1.0, 0.0]]], R=[0.0, 1.0], gamma=0.5)
    >>> result = value_iteration(mdp)
    >>> np.round(result.V, 6), result.policy
    (array([1., 2.]), array([1, 0]))
    """
    R = _reward(mdp, R)
    tol = check_nonnegative("tol", tol)
    V = np.zeros(mdp.n_states) if V0 is None else validate_reward(V0, mdp.n_states, "V0").copy()
    threshold = tol * (1 - mdp.gamma) / (2 * mdp.gamma) if mdp.gamma > 0 else np.inf
    history = [V.copy()] if keep_history else []
    for k in range(1, max_iter + 1):
        V_new = q_values(mdp, V, R).max(axis=0)
        if keep_history:
            history.append(V_new.copy())
        done = np.max(np.abs(V_new - V)) < threshold
        V = V_new
        if done:
            return PlanningResult(V=V, policy=greedy_policy(mdp, V, R), n_iter=k, history=tuple(history))
    raise RuntimeError(
        f"value_iteration did not reach tol={tol} in max_iter={max_iter} sweeps; "
        "raise max_iter or tol, or use policy_iteration"
    )


def policy_iteration(
    mdp: FiniteMDP,
    *,
    R: ArrayLike | None = None,
    policy0: ArrayLike | None = None,
    max_iter: int = 10_000,
) -> PlanningResult:
    """Exact policy iteration: evaluate by a linear solve, improve greedily, until stable.

    Evaluation is eq. (policy-evaluation), improvement eq. (policy-improvement) of
    ``book/02_rl_review.md``.

    The improvement step keeps the current action when it is tied with the best (within
    1e-12 relative), so the algorithm cannot cycle between tied policies.

    Examples
    --------
    >>> mdp = FiniteMDP([np.eye(2), [[0.0, 1.0], [1.0, 0.0]]], R=[0.0, 1.0], gamma=0.5)
    >>> result = policy_iteration(mdp)
    >>> result.V, result.policy
    (array([1., 2.]), array([1, 0]))
    """
    R = _reward(mdp, R)
    policy = np.zeros(mdp.n_states, dtype=np.int_) if policy0 is None else mdp.check_policy(policy0)
    history = [policy.copy()]
    states = np.arange(mdp.n_states)
    for k in range(1, max_iter + 1):
        V = _solve_bellman(mdp, mdp.policy_transitions(policy), R)
        Q = q_values(mdp, V, R)
        best = Q.max(axis=0)
        slack = 1e-12 * max(1.0, float(np.max(np.abs(best))))
        keep = Q[policy, states] >= best - slack
        new_policy = np.where(keep, policy, np.argmax(Q, axis=0))
        if np.array_equal(new_policy, policy):
            return PlanningResult(V=V, policy=policy, n_iter=k, history=tuple(history))
        policy = new_policy
        history.append(policy.copy())
    raise RuntimeError(f"policy_iteration did not converge in max_iter={max_iter} iterations")
