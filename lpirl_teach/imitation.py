"""Passive, active and interactive imitation learning on a finite MDP.

The three kinds of ``book/03_imitation_learning.md`` (its table (il-kinds)), each built from
the same expert demonstrations:

* **behaviour cloning** (passive): supervised learning of pi(a | s) from the expert's
  (s_t, a_t) pairs, by minimising the loss of eq. (bc-loss),
  argmin_theta sum_t l(pi_theta(. | s_t), a_t), with the cross-entropy
  l = -log pi_theta(a_t | s_t) (the lecture's eq. (5)). Two models: a table of counts
  (:func:`behaviour_cloning`) and a multinomial logistic regression on state features
  (:func:`behaviour_cloning_features`);
* **DAgger** (interactive, Ross, Gordon & Bagnell 2011; algorithm (dagger)): the learner acts, the oracle labels
  the states the learner visits, the data set grows, the learner is refitted
  (:func:`dagger`);
* **LP-IRL from demonstrations** (active): estimate the expert's policy from the
  demonstrations, recover a reward with the finite LP of Ng & Russell (2000, section 3), and
  plan on it (:func:`lp_irl_from_demonstrations`).

Policies learned here may be stochastic: they are (S, A) arrays whose row ``s`` is the
distribution of the action taken in ``s``. :func:`policy_value` evaluates them exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.optimize as opt
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from lpirl_teach.irl.finite import (
    IRLResult,
    LPSolveError,
    _min_other_margins,
    irl_margins,
    lp_irl,
    margin_matrices,
)
from lpirl_teach.mdp import FiniteMDP, check_count, check_nonnegative, validate_policy, validate_reward
from lpirl_teach.planning import PlanningResult, _solve_bellman, policy_iteration
from lpirl_teach.rollouts import Trajectories, sample_stochastic_trajectories, sample_trajectories

__all__ = [
    "DAggerIteration",
    "DAggerResult",
    "IRLFromDemonstrations",
    "LearnedPolicy",
    "action_counts",
    "behaviour_cloning",
    "behaviour_cloning_features",
    "cross_entropy_loss",
    "dagger",
    "denoise_reward",
    "estimate_expert_policy",
    "expected_return",
    "grid_features",
    "lp_irl_from_demonstrations",
    "optimal_action_fraction",
    "policy_matrix",
    "policy_value",
]

Unseen = Literal["uniform"] | int


# --- policies as (S, A) arrays ---------------------------------------------------------------
def policy_matrix(policy: ArrayLike, n_states: int, n_actions: int) -> NDArray[np.float64]:
    """A policy as an (S, A) array of action probabilities.

    A deterministic policy of shape (S,) becomes one-hot rows; an (S, A) array is checked
    (non-negative rows summing to 1) and returned as floats.

    >>> policy_matrix([1, 0], 2, 2)
    array([[0., 1.],
           [1., 0.]])
    >>> policy_matrix([[0.5, 0.5], [0.2, 0.7]], 2, 2)
    Traceback (most recent call last):
    ...
    ValueError: policy row 1 sums to 0.900, not 1
    """
    arr = np.asarray(policy)
    if arr.ndim == 1:
        det = validate_policy(arr, n_states, n_actions)
        out = np.zeros((n_states, n_actions))
        out[np.arange(n_states), det] = 1.0
        return out
    arr = np.asarray(arr, dtype=np.float64)
    if arr.shape != (n_states, n_actions):
        raise ValueError(
            f"policy must have shape ({n_states},) (an action per state) or ({n_states}, "
            f"{n_actions}) (action probabilities per state), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError("policy probabilities must be finite and non-negative")
    sums = arr.sum(axis=1)
    bad = np.flatnonzero(np.abs(sums - 1.0) > 1e-8)
    if bad.size:
        raise ValueError(f"policy row {int(bad[0])} sums to {sums[bad[0]]:.3f}, not 1")
    return arr


def _stochastic_P_pi(mdp: FiniteMDP, probabilities: NDArray[np.float64]):
    """P_pi(s, s') = sum_a pi(a | s) P_a(s, s'), dense or CSR as P is stored."""
    if mdp.is_sparse:
        out = sp.csr_matrix((mdp.n_states, mdp.n_states))
        for a in range(mdp.n_actions):
            out = out + sp.diags(probabilities[:, a]) @ mdp.P[a]
        return sp.csr_matrix(out)
    return np.einsum("sa,ast->st", probabilities, np.asarray(mdp.P))


def policy_value(mdp: FiniteMDP, policy: ArrayLike, R: ArrayLike | None = None) -> NDArray[np.float64]:
    """V^pi of a deterministic (S,) or stochastic (S, A) policy: (I - gamma P_pi) V = R.

    For a stochastic policy P_pi(s, s') = sum_a pi(a | s) P_a(s, s') (eq. (policy-evaluation)
    of ``book/02_rl_review.md`` with the policy's mixture of transition rows).

    >>> mdp = FiniteMDP([np.eye(2), [[0.0, 1.0], [1.0, 0.0]]], R=[0.0, 1.0], gamma=0.5)
    >>> policy_value(mdp, [[0.0, 1.0], [1.0, 0.0]])      # switch to 1, then stay
    array([1., 2.])
    >>> policy_value(mdp, [[1.0, 0.0], [0.5, 0.5]])      # V(1) = 1 + 0.5 (V(1) + V(0)) / 2
    array([0.        , 1.33333333])
    """
    R = mdp.R if R is None else validate_reward(R, mdp.n_states)
    probs = policy_matrix(policy, mdp.n_states, mdp.n_actions)
    return _solve_bellman(mdp, _stochastic_P_pi(mdp, probs), R)


def expected_return(mdp: FiniteMDP, policy: ArrayLike, R: ArrayLike | None = None) -> float:
    """E_{s_0 ~ initial}[V^pi(s_0)]: the true discounted return of a policy from the start.

    >>> mdp = FiniteMDP([np.eye(2), [[0.0, 1.0], [1.0, 0.0]]], R=[0.0, 1.0], gamma=0.5,
    ...                 initial=[1.0, 0.0])
    >>> expected_return(mdp, [1, 0])
    1.0
    """
    return float(mdp.initial @ policy_value(mdp, policy, R))


def optimal_action_fraction(
    policy: ArrayLike, optimal_mask: ArrayLike, states: ArrayLike | None = None
) -> float:
    """The fraction of ``states`` where ``policy`` takes an optimal action.

    For a stochastic policy this is the average probability of an optimal action. Tied
    optimal actions all count (``optimal_mask`` from :func:`lpirl_teach.optimal_actions`).

    Parameters
    ----------
    policy : array_like, shape (S,) or (S, A)
    optimal_mask : array_like of bool, shape (S, A)
    states : array_like of int, optional
        The states to average over (all by default; the experiments leave out wall cells).

    >>> optimal_action_fraction([0, 1], [[True, False], [True, False]])
    0.5
    """
    mask = np.asarray(optimal_mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"optimal_mask must have shape (S, A), got shape {mask.shape}")
    probs = policy_matrix(policy, *mask.shape)
    per_state = (probs * mask).sum(axis=1)
    if states is not None:
        per_state = per_state[np.asarray(states, dtype=np.int_)]
    return float(per_state.mean())


@dataclass(frozen=True)
class LearnedPolicy:
    """A policy learned from labelled states.

    Attributes
    ----------
    probabilities : ndarray, shape (S, A)
        The model's estimate of pi*(a | s).
    acting : ndarray, shape (S, A)
        The distribution the learner acts with (the argmax of ``probabilities`` at states it
        has data for when ``act="greedy"``; see the fitting functions for unseen states).
    seen : ndarray of bool, shape (S,)
        The states that appear in the training data.
    method : str
        "tabular" or "features".
    loss : float
        The training loss of eq. (bc-loss) at the fitted model (cross-entropy; for
        ``"features"`` plus the ridge term).
    n_labels : int
        The number of (s, a) pairs it was trained on.
    theta : ndarray, shape (d, A), or None
        The logistic-regression weights (``"features"`` only).
    """

    probabilities: NDArray[np.float64]
    acting: NDArray[np.float64]
    seen: NDArray[np.bool_]
    method: str
    loss: float
    n_labels: int
    theta: NDArray[np.float64] | None = None

    @property
    def policy(self) -> NDArray[np.int_]:
        """The most likely action of ``acting`` in each state (lowest index on ties)."""
        return np.argmax(self.acting, axis=1)


def _check_pairs(states: ArrayLike, actions: ArrayLike, n_states: int, n_actions: int):
    s = np.asarray(states).ravel()
    a = np.asarray(actions).ravel()
    if s.shape != a.shape:
        raise ValueError(f"states and actions must have the same length, got {s.size} and {a.size}")
    if s.size == 0:
        raise ValueError("behaviour cloning needs at least one (state, action) pair")
    for name, x, n in (("states", s, n_states), ("actions", a, n_actions)):
        if not np.issubdtype(x.dtype, np.integer):
            raise TypeError(f"{name} must hold integer indices, got dtype {x.dtype}")
        if x.min() < 0 or x.max() >= n:
            raise ValueError(f"{name} must be in 0..{n - 1}, got values in {x.min()}..{x.max()}")
    return s.astype(np.int_), a.astype(np.int_)


def action_counts(states: ArrayLike, actions: ArrayLike, n_states: int, n_actions: int) -> NDArray[np.float64]:
    """N(s, a): how many times ``a`` was taken in ``s`` in the data, shape (S, A).

    >>> action_counts([0, 0, 1], [1, 1, 0], 3, 2)
    array([[0., 2.],
           [1., 0.],
           [0., 0.]])
    """
    s, a = _check_pairs(states, actions, n_states, n_actions)
    counts = np.zeros((n_states, n_actions))
    np.add.at(counts, (s, a), 1.0)
    return counts


def _greedy_rows(probabilities: NDArray[np.float64]) -> NDArray[np.float64]:
    """Uniform over the tied argmax actions of each row."""
    best = probabilities >= probabilities.max(axis=1, keepdims=True) - 1e-12
    return best / best.sum(axis=1, keepdims=True)


def _check_act(act: str) -> None:
    if act not in ("greedy", "sample"):
        raise ValueError(f"act must be 'greedy' or 'sample', got {act!r}")


def behaviour_cloning(
    states: ArrayLike,
    actions: ArrayLike,
    n_states: int,
    n_actions: int,
    *,
    smoothing: float = 1.0,
    unseen: Unseen = "uniform",
    act: str = "greedy",
) -> LearnedPolicy:
    """Tabular behaviour cloning: the minimiser of eq. (bc-loss) over all tables pi(a | s).

    With the cross-entropy loss, sum_t -log pi(a_t | s_t) is minimised by the empirical
    frequencies N(s, a) / N(s); additive smoothing (a Dirichlet prior) gives

        pi_hat(a | s) = (N(s, a) + alpha) / (N(s) + A alpha).

    At a state never seen in the data the estimate carries no information about the expert.
    What the learner does there is a choice, made explicit by ``unseen``:

    * ``"uniform"`` (default): act uniformly at random -- no action is preferred without data;
    * an action index: always take that fixed action (e.g. ``Action.UP``).

    Parameters
    ----------
    states, actions : array_like of int, shape (N,)
        The labelled pairs (s_t, a_t), e.g. ``Trajectories.state_action_pairs()``.
    n_states, n_actions : int
    smoothing : float
        alpha >= 0 of the estimate above.
    unseen : "uniform" or int
        The action distribution at states without data (see above).
    act : {"greedy", "sample"}
        At seen states act with the most frequent action (ties shared uniformly), or sample
        from pi_hat.

    Returns
    -------
    LearnedPolicy

    Examples
    --------
    >>> bc = behaviour_cloning([0, 0, 0, 1], [1, 1, 0, 0], 3, 2)
    >>> bc.probabilities          # state 2 unseen: the smoothed estimate is uniform
    array([[0.4       , 0.6       ],
           [0.66666667, 0.33333333],
           [0.5       , 0.5       ]])
    >>> bc.acting
    array([[0. , 1. ],
           [1. , 0. ],
           [0.5, 0.5]])
    >>> behaviour_cloning([0], [1], 2, 2, unseen=0).acting[1]   # fixed default action
    array([1., 0.])
    """
    smoothing = check_nonnegative("smoothing", smoothing)
    _check_act(act)
    counts = action_counts(states, actions, n_states, n_actions)
    n_s = counts.sum(axis=1, keepdims=True)
    seen = n_s[:, 0] > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        probabilities = (counts + smoothing) / (n_s + n_actions * smoothing)
    # Unseen with alpha = 0 is 0/0: fall back to the prior's limit, uniform.
    probabilities[~seen] = 1.0 / n_actions
    acting = _greedy_rows(probabilities) if act == "greedy" else probabilities.copy()
    if isinstance(unseen, str):
        if unseen != "uniform":
            raise ValueError(f"unseen must be 'uniform' or an action index, got {unseen!r}")
        acting[~seen] = 1.0 / n_actions
    else:
        if isinstance(unseen, bool) or not isinstance(unseen, (int, np.integer)) or not 0 <= unseen < n_actions:
            raise ValueError(f"unseen must be 'uniform' or an action in 0..{n_actions - 1}, got {unseen!r}")
        acting[~seen] = 0.0
        acting[~seen, int(unseen)] = 1.0
    loss = cross_entropy_loss(probabilities, states, actions)
    return LearnedPolicy(
        probabilities=probabilities,
        acting=acting,
        seen=seen,
        method="tabular",
        loss=loss,
        n_labels=int(counts.sum()),
    )


def cross_entropy_loss(probabilities: ArrayLike, states: ArrayLike, actions: ArrayLike) -> float:
    """sum_t -log pi(a_t | s_t): the loss of eq. (bc-loss) with the cross-entropy l.

    >>> round(cross_entropy_loss([[0.5, 0.5]], [0, 0], [0, 1]), 6)   # 2 log 2
    1.386294
    """
    probs = np.asarray(probabilities, dtype=np.float64)
    s, a = _check_pairs(states, actions, *probs.shape)
    with np.errstate(divide="ignore"):
        return float(-np.log(probs[s, a]).sum())


def grid_features(world) -> NDArray[np.float64]:
    """One-hot row and one-hot column of every cell of a grid world, shape (S, 2n).

    A logistic regression on these features scores each action by a row term plus a column
    term, so a label at one cell informs every cell in the same row and column: the learner
    generalises to states it has never seen, which the table cannot.

    >>> from lpirl_teach.envs.gridworld import GridWorld
    >>> grid_features(GridWorld(n=2))
    array([[1., 0., 1., 0.],
           [1., 0., 0., 1.],
           [0., 1., 1., 0.],
           [0., 1., 0., 1.]])
    """
    rows, cols = np.divmod(np.arange(world.n_states), world.n)
    phi = np.zeros((world.n_states, 2 * world.n))
    phi[np.arange(world.n_states), rows] = 1.0
    phi[np.arange(world.n_states), world.n + cols] = 1.0
    return phi


def _softmax(logits: NDArray[np.float64]) -> NDArray[np.float64]:
    z = logits - logits.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


def behaviour_cloning_features(
    features: ArrayLike,
    states: ArrayLike,
    actions: ArrayLike,
    n_actions: int,
    *,
    l2: float = 1e-2,
    act: str = "greedy",
) -> LearnedPolicy:
    """Behaviour cloning with a multinomial logistic regression on state features, eq. (bc-softmax).

    pi_theta(a | s) = exp(phi(s)^T theta_a) / sum_b exp(phi(s)^T theta_b), with theta fitted by
    L-BFGS on the loss of eq. (bc-loss) (the lecture's eq. (5)) plus a ridge term:

        L(theta) = sum_t -log pi_theta(a_t | s_t) + (l2 / 2) ||theta||^2.

    The ridge term is there because demonstrations of a deterministic expert are usually
    separable: without it the loss has no minimiser (it decreases as ||theta|| grows).
    Features make the learner generalise, so unseen states get the model's prediction.

    Parameters
    ----------
    features : array_like, shape (S, d)
        phi(s) for every state (e.g. :func:`grid_features`).
    states, actions : array_like of int, shape (N,)
    n_actions : int
    l2 : float
        The ridge weight, > 0.
    act : {"greedy", "sample"}
        Act with the most likely action, or sample from pi_theta.

    Returns
    -------
    LearnedPolicy
        With ``theta`` of shape (d, A) and ``loss`` = L(theta) at the optimum.

    Examples
    --------
    Two states with features (1, 0) and (0, 1), labelled with different actions; a third
    state (1, 1) was never seen and gets the model's extrapolation:

    >>> phi = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    >>> bc = behaviour_cloning_features(phi, [0, 0, 1], [0, 0, 1], 2, l2=0.1)
    >>> bc.policy[:2], bool(bc.seen[2])
    (array([0, 1]), False)
    >>> bool(np.allclose(bc.probabilities.sum(axis=1), 1.0))
    True
    """
    phi = np.asarray(features, dtype=np.float64)
    if phi.ndim != 2:
        raise ValueError(f"features must have shape (S, d), got shape {phi.shape}")
    l2 = check_nonnegative("l2", l2)
    if l2 == 0:
        raise ValueError("l2 must be > 0: separable demonstrations have no unregularised minimiser")
    _check_act(act)
    S, d = phi.shape
    counts = action_counts(states, actions, S, n_actions)
    n_s = counts.sum(axis=1)

    # The loss only depends on the data through N(s, a), so it costs O(S d A), not O(N d A).
    def loss_and_grad(flat: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        theta = flat.reshape(d, n_actions)
        logits = phi @ theta
        z = logits - logits.max(axis=1, keepdims=True)
        log_p = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
        loss = -(counts * log_p).sum() + 0.5 * l2 * (flat @ flat)
        grad = phi.T @ (n_s[:, None] * np.exp(log_p) - counts) + l2 * theta
        return float(loss), grad.ravel()

    solution = opt.minimize(
        loss_and_grad, np.zeros(d * n_actions), jac=True, method="L-BFGS-B",
        options={"maxiter": 5000, "ftol": 1e-14, "gtol": 1e-9},
    )
    # The loss is convex, so a small gradient certifies the optimum even when the line search
    # stops early ("ABNORMAL") in the last digits.
    gradient_norm = float(np.max(np.abs(loss_and_grad(solution.x)[1])))
    if gradient_norm > 1e-6 * max(1.0, float(counts.sum())):
        raise RuntimeError(
            f"L-BFGS did not reach the minimum of the behaviour-cloning loss (largest gradient "
            f"entry {gradient_norm:.2g}): {solution.message}"
        )
    theta = solution.x.reshape(d, n_actions)
    probabilities = _softmax(phi @ theta)
    acting = _greedy_rows(probabilities) if act == "greedy" else probabilities.copy()
    return LearnedPolicy(
        probabilities=probabilities,
        acting=acting,
        seen=n_s > 0,
        method="features",
        loss=float(solution.fun),
        n_labels=int(counts.sum()),
        theta=theta,
    )


# --- DAgger ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class DAggerIteration:
    """One round of DAgger.

    Attributes
    ----------
    iteration : int
        0 for the fit on the expert's own demonstrations, then 1, 2, ...
    n_new_labels : int
        Oracle labels added in this round (the states visited by the rolled-out policy).
    n_labels : int
        The size of the aggregated data set after this round.
    policy : LearnedPolicy
        The learner fitted on the aggregated data set after this round.
    """

    iteration: int
    n_new_labels: int
    n_labels: int
    policy: LearnedPolicy


@dataclass(frozen=True)
class DAggerResult:
    """The answer of :func:`dagger`: the last policy, the per-round history, the data."""

    policy: LearnedPolicy
    history: tuple[DAggerIteration, ...]
    states: NDArray[np.int_]
    actions: NDArray[np.int_]

    @property
    def n_labels(self) -> int:
        """Total oracle labels used (the demonstrations' included)."""
        return int(self.states.size)


def _fit(learner: str, states, actions, n_states, n_actions, features, smoothing, unseen, l2) -> LearnedPolicy:
    if learner == "tabular":
        return behaviour_cloning(states, actions, n_states, n_actions, smoothing=smoothing, unseen=unseen)
    if learner == "features":
        if features is None or np.ndim(features) != 2 or np.shape(features)[0] != n_states:
            raise ValueError(
                f"learner='features' needs features of shape ({n_states}, d) (phi(s) for every "
                f"state of the MDP), got {None if features is None else np.shape(features)}"
            )
        return behaviour_cloning_features(features, states, actions, n_actions, l2=l2)
    raise ValueError(f"learner must be 'tabular' or 'features', got {learner!r}")


def dagger(
    mdp: FiniteMDP,
    expert_policy: ArrayLike,
    *,
    n_iterations: int = 5,
    n_initial: int = 1,
    n_trajectories: int = 1,
    horizon: int = 20,
    beta: float = 0.0,
    learner: str = "tabular",
    features: ArrayLike | None = None,
    smoothing: float = 1.0,
    unseen: Unseen = "uniform",
    l2: float = 1e-2,
    seed: int | np.random.Generator | None = None,
    start: int | ArrayLike | None = None,
    demonstrations: Trajectories | None = None,
) -> DAggerResult:
    """DAgger (Ross, Gordon & Bagnell 2011), algorithm (dagger) of ``book/03_imitation_learning.md``.

    Round 0: D_0 = ``n_initial`` expert demonstrations; fit pi_1 on D_0 (this is behaviour
    cloning). Round i = 1..``n_iterations``: roll out the mixture
    beta pi* + (1 - beta) pi_i for ``n_trajectories`` trajectories of ``horizon`` steps, ask the
    oracle pi* for its action at every visited state s_0..s_{H-1}, set
    D_i = D_{i-1} + {(s, pi*(s))}, fit pi_{i+1} on D_i. The data set grows by exactly
    ``n_trajectories * horizon`` labels per round.

    Parameters
    ----------
    mdp : FiniteMDP
        The environment the learner acts in (its reward is never used).
    expert_policy : array_like of int, shape (S,)
        The oracle pi*, asked for labels.
    n_iterations : int
        Rounds after round 0.
    n_initial, n_trajectories, horizon : int
        Demonstrations in round 0; rollouts per round; steps per trajectory.
    beta : float in [0, 1]
        Probability that the oracle, not the learner, acts at each step of a rollout.
    learner : {"tabular", "features"}
        :func:`behaviour_cloning` or :func:`behaviour_cloning_features`.
    features, smoothing, unseen, l2
        Passed to the learner.
    seed : int or Generator, optional
    start : int or array_like, optional
        Start state or distribution (``mdp.initial`` by default).
    demonstrations : Trajectories, optional
        Expert demonstrations to use as D_0 instead of sampling ``n_initial`` new ones (so
        that DAgger and behaviour cloning can start from the same data).

    Returns
    -------
    DAggerResult
        ``history[i]`` is round i; ``policy`` is the last round's learner.

    Examples
    --------
    >>> from lpirl_teach.envs.gridworld import GridWorld
    >>> world = GridWorld(n=3)
    >>> expert = policy_iteration(world.mdp).policy
    >>> result = dagger(world.mdp, expert, n_iterations=2, horizon=4, seed=0)
    >>> [(h.iteration, h.n_new_labels, h.n_labels) for h in result.history]
    [(0, 4, 4), (1, 4, 8), (2, 4, 12)]
    >>> dagger(world.mdp, expert, learner="features", features=grid_features(GridWorld(n=4)))
    Traceback (most recent call last):
    ...
    ValueError: learner='features' needs features of shape (9, d) (phi(s) for every state of the MDP), got (16, 8)
    """
    expert = mdp.check_policy(expert_policy)
    if not 0.0 <= float(beta) <= 1.0:
        raise ValueError(f"beta must be a probability in [0, 1], got {beta!r}")
    for name, value, low in (("n_iterations", n_iterations, 0), ("n_initial", n_initial, 1),
                             ("n_trajectories", n_trajectories, 1), ("horizon", horizon, 1)):
        check_count(name, value, low)
    rng = np.random.default_rng(seed)
    S, A = mdp.n_states, mdp.n_actions
    if demonstrations is None:
        demonstrations = sample_trajectories(mdp, expert, n_initial, horizon, seed=rng, start=start)
    states, actions = demonstrations.state_action_pairs()
    fit = lambda s, a: _fit(learner, s, a, S, A, features, smoothing, unseen, l2)  # noqa: E731
    policy = fit(states, actions)
    history = [DAggerIteration(0, states.size, states.size, policy)]
    expert_rows = policy_matrix(expert, S, A)
    for i in range(1, n_iterations + 1):
        mixture = beta * expert_rows + (1.0 - beta) * policy.acting
        rollouts = sample_stochastic_trajectories(mdp, mixture, n_trajectories, horizon, seed=rng, start=start)
        visited = rollouts.states[:, :-1].ravel()
        # The oracle labels every visited state with its own action, whoever acted there.
        states = np.concatenate([states, visited])
        actions = np.concatenate([actions, expert[visited]])
        policy = fit(states, actions)
        history.append(DAggerIteration(i, visited.size, states.size, policy))
    return DAggerResult(policy=policy, history=tuple(history), states=states, actions=actions)


# --- LP-IRL from demonstrations (active) -----------------------------------------------------
def estimate_expert_policy(
    states: ArrayLike, actions: ArrayLike, n_states: int, n_actions: int
) -> tuple[NDArray[np.int_], NDArray[np.bool_]]:
    """The expert's majority action at each visited state, and which states were visited.

    Returns ``(policy, visited)``: ``policy[s]`` is the most frequent action in ``s`` (lowest
    index on ties) and is -1 where ``visited[s]`` is False -- the demonstrations say nothing
    about those states, and the caller must decide what to do there.

    >>> estimate_expert_policy([0, 0, 0, 2], [1, 1, 0, 3], 3, 4)
    (array([ 1, -1,  3]), array([ True, False,  True]))
    """
    counts = action_counts(states, actions, n_states, n_actions)
    visited = counts.sum(axis=1) > 0
    policy = np.where(visited, np.argmax(counts, axis=1), -1)
    return policy, visited


@dataclass(frozen=True)
class IRLFromDemonstrations:
    """The answer of :func:`lp_irl_from_demonstrations`.

    Attributes
    ----------
    reward : ndarray, shape (S,)
        The recovered reward.
    estimated_policy : ndarray of int, shape (S,)
        The expert policy given to the LP: majority actions at visited states, the fill
        elsewhere.
    visited : ndarray of bool, shape (S,)
    unvisited : str
        "fill" or "exclude" (see :func:`lp_irl_from_demonstrations`).
    objective : float
        The LP's objective at ``reward`` (over the constrained states), after entries at
        solver-noise level (|R_s| <= 1e-7 max(r_max, 1)) are set to 0.
    margins : ndarray, shape (A, S)
        The margins of ``estimated_policy`` under ``reward`` (all states).
    planned : PlanningResult
        Policy iteration on ``reward`` in the MDP.
    status : str
    """

    reward: NDArray[np.float64]
    estimated_policy: NDArray[np.int_]
    visited: NDArray[np.bool_]
    unvisited: str
    objective: float
    margins: NDArray[np.float64]
    planned: PlanningResult
    status: str


def _lp_irl_on_states(
    mdp: FiniteMDP, policy: NDArray[np.int_], constrained: NDArray[np.bool_], l1_penalty: float, r_max: float
) -> tuple[NDArray[np.float64], float, str]:
    """Eq. (lp-irl-finite) with the margin terms and constraints kept only on ``constrained`` states.

    Variables x = [R+, R-, t] (t only for constrained states); HiGHS through scipy's linprog:
    minimise -sum(t) + lambda sum(R+ + R-) s.t. t_s <= margin(a, s) for a != pi(s), t >= 0
    (so every kept margin is >= 0), 0 <= R+, R- <= r_max.
    """
    from scipy.optimize import linprog

    S, A = mdp.n_states, mdp.n_actions
    G = margin_matrices(mdp, policy)
    rows_s = np.flatnonzero(constrained)
    k = rows_s.size
    blocks = []
    for a in range(A):
        keep = rows_s[policy[rows_s] != a]
        if keep.size == 0:
            continue
        D = G[a][keep]
        pick = np.zeros((keep.size, k))
        pick[np.arange(keep.size), np.searchsorted(rows_s, keep)] = 1.0
        blocks.append(np.hstack([-D, D, pick]))
    c = np.concatenate([np.full(2 * S, l1_penalty), -np.ones(k)])
    A_ub = np.vstack(blocks) if blocks else None
    b_ub = np.zeros(A_ub.shape[0]) if blocks else None
    bounds = [(0.0, r_max)] * (2 * S) + [(0.0, None)] * k
    result = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if result.status != 0:
        raise LPSolveError(f"HiGHS failed on the LP-IRL problem from demonstrations: {result.message}")
    reward = np.clip(result.x[:S] - result.x[S : 2 * S], -r_max, r_max)
    return reward, float(-result.fun), str(result.message)


#: Recovered reward entries at most this (times max(r_max, 1)) are solver noise, set to 0.
_REWARD_NOISE = 1e-7


def denoise_reward(reward: ArrayLike, r_max: float = 1.0) -> NDArray[np.float64]:
    """Set the entries of a recovered reward with |R_s| <= 1e-7 max(r_max, 1) to exactly 0.

    An interior-point LP solver returns ~1e-9 where the optimum is 0; planning on such a
    reward would follow the noise. (Rescaling the answer instead would stretch the noise into
    a fake reward: one of the bugs listed in the errata chapter.)

    >>> denoise_reward([1.0, 3e-9, -0.5])
    array([ 1. ,  0. , -0.5])
    """
    r = np.asarray(reward, dtype=np.float64)
    return np.where(np.abs(r) <= _REWARD_NOISE * max(float(r_max), 1.0), 0.0, r)


def _objective(margins, policy, reward, l1_penalty, states=None) -> float:
    """sum over ``states`` (all by default) of min_{a != pi(s)} margin - lambda ||R||_1."""
    smallest = _min_other_margins(margins, policy)
    if states is not None:
        smallest = smallest[states]
    return float(smallest.sum() - l1_penalty * np.abs(reward).sum())


def lp_irl_from_demonstrations(
    mdp: FiniteMDP,
    demonstrations: Trajectories | tuple[ArrayLike, ArrayLike],
    *,
    l1_penalty: float = 0.0,
    r_max: float = 1.0,
    unvisited: str = "exclude",
    fill: ArrayLike | int = 0,
    scale_penalty: bool = False,
) -> IRLFromDemonstrations:
    """Active imitation: estimate pi* from demonstrations, recover R by LP-IRL, plan on R.

    1. pi_hat(s) = the majority action at each visited state (:func:`estimate_expert_policy`).
    2. States never visited get an action from ``fill`` (one action index for all, or a
       full (S,) policy such as a feature-based clone's guess): the finite LP needs a complete
       policy to form P_pi and V^pi = (I - gamma P_pi)^{-1} R.
    3. The finite LP of Ng & Russell (2000, section 3), eq. (lp-irl-finite), with the dynamics
       known (the "active" column of table (il-kinds)). With ``unvisited="fill"`` every state is
       constrained, so the fill is treated as if the expert had shown it -- a wrong guess
       forces a reward under which the wrong action is optimal. With ``unvisited="exclude"``
       the margin terms and constraints of unvisited states are dropped; the fill then only
       enters through P_pi in V^pi. Neither is exact: Theorem 3 characterises a full policy,
       and what the expert does off its demonstrations is not observed.
    4. Policy iteration on the recovered reward in ``mdp`` (the same dynamics, or changed ones
       for transfer: call :func:`lpirl_teach.policy_iteration` with ``R=result.reward``).

    Parameters
    ----------
    mdp : FiniteMDP
        The known dynamics (its reward is not used).
    demonstrations : Trajectories or (states, actions)
    l1_penalty, r_max : float
        lambda and R_max of the LP.
    unvisited : {"exclude", "fill"}
    fill : int or array_like of int, shape (S,)
        The action(s) assumed at unvisited states.
    scale_penalty : bool
        With ``unvisited="exclude"``, use lambda |S_visited| / |S| instead of lambda, so that
        the penalty is weighed against as large a share of the margin terms as with a full
        policy. Without it a lambda that recovers the true reward from the full policy
        (lambda = 4 on the 5 x 5 grid) drives the answer to R = 0 when few states are visited.

    Returns
    -------
    IRLFromDemonstrations

    Examples
    --------
    With demonstrations that visit every state, "exclude" and "fill" are the same LP as
    :func:`lpirl_teach.lp_irl` on the estimated policy:

    >>> P = np.array([np.eye(2), [[0.0, 1.0], [1.0, 0.0]]])   # stay / switch
    >>> mdp = FiniteMDP(P, gamma=0.5)
    >>> result = lp_irl_from_demonstrations(mdp, ([0, 1, 1], [1, 0, 0]))
    >>> np.round(result.reward, 6) + 0.0, result.planned.policy
    (array([-1.,  1.]), array([1, 0]))
    """
    if isinstance(demonstrations, Trajectories):
        states, actions = demonstrations.state_action_pairs()
    else:
        states, actions = demonstrations
    if unvisited not in ("exclude", "fill"):
        raise ValueError(f"unvisited must be 'exclude' or 'fill', got {unvisited!r}")
    l1_penalty = check_nonnegative("l1_penalty", l1_penalty)
    r_max = check_nonnegative("r_max", r_max)
    S, A = mdp.n_states, mdp.n_actions
    majority, visited = estimate_expert_policy(states, actions, S, A)
    fill_policy = np.full(S, fill) if np.ndim(fill) == 0 else np.asarray(fill)
    fill_policy = validate_policy(fill_policy, S, A)
    estimated = np.where(visited, majority, fill_policy)
    if scale_penalty and unvisited == "exclude":
        l1_penalty *= visited.sum() / S
    if unvisited == "fill" or visited.all():
        irl: IRLResult = lp_irl(mdp, estimated, l1_penalty=l1_penalty, r_max=r_max)
        reward, status = irl.reward, irl.status
    else:
        reward, objective, status = _lp_irl_on_states(mdp, estimated, visited, l1_penalty, r_max)
    # The interior-point solver leaves ~1e-9 where the optimum is 0. Planning would follow that
    # noise (policy iteration breaks ties relative to the largest value), so it is zeroed:
    # a reward that is 0 everywhere then plans the tie-break policy, visibly, not a random one.
    reward = denoise_reward(reward, r_max)
    margins = irl_margins(mdp, estimated, reward)
    objective = _objective(margins, estimated, reward, l1_penalty, visited if unvisited == "exclude" else None)
    planned = policy_iteration(mdp, R=reward)
    return IRLFromDemonstrations(
        reward=reward,
        estimated_policy=estimated,
        visited=visited,
        unvisited=unvisited,
        objective=objective,
        margins=margins,
        planned=planned,
        status=status,
    )
