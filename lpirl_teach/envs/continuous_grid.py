"""The continuous 1 x 1 grid world of Ng & Russell (2000), their sampled-trajectory experiment.

States are points (x, y) of the unit square [0, 1]^2 (x to the right, y up). The four compass
actions of :class:`~lpirl_teach.envs.gridworld.Action` (the one place the action order lives;
UP is +y) move the point by ``step`` = 0.2 in the intended direction, plus noise, and the result
is truncated to the square. The true reward is 1 on the (non-absorbing) square
[0.8, 1] x [0.8, 1] and 0 elsewhere; gamma = 0.9.

The paper does not give the noise distribution. Here it is **uniform on [-noise, noise]^2,
independent in x and y, with noise = 0.1 by default** (so the noise never exceeds half a step
and never reverses a move).

For planning, :meth:`ContinuousGridWorld.discretise` builds an ``n x n`` finite MDP (the paper:
50 x 50) whose states are the cells; a cell is represented by its centre, and the transition
probabilities from a cell are the exact probabilities that the noisy, truncated move from its
centre lands in each cell (products of 1-D interval overlaps, since the noise is independent
per coordinate and truncation acts per coordinate). A continuous state is mapped to the cell
that contains it (:meth:`ContinuousGridModel.cell_of`), so a policy of the finite MDP is a
piecewise-constant policy of the continuous world.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from numbers import Real

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from lpirl_teach.envs.gridworld import Action
from lpirl_teach.mdp import (
    FiniteMDP,
    check_action_batch,
    check_count,
    check_gamma,
    check_nonnegative,
    validate_policy,
)

__all__ = ["ContinuousGridModel", "ContinuousGridWorld", "MOVES"]

#: The (dx, dy) direction of each action index, from the grid world's (row, col) deltas
#: (row 0 is the top there, so moving up one row is +y here).
MOVES = np.array([[dc, -dr] for dr, dc in (a.delta for a in Action)], dtype=np.float64)


@dataclass(frozen=True)
class ContinuousGridWorld:
    """The continuous grid world simulator, vectorised over many states.

    Parameters
    ----------
    step_size : float
        The length of an intended move (the paper: 0.2).
    noise : float
        Half-width of the uniform noise added to each coordinate (0.1 here; not in the paper).
    gamma : float
        The discount (the paper: 0.9).
    goal_low : float
        The reward is 1 on [goal_low, 1]^2 (the paper: 0.8).

    Examples
    --------
    >>> world = ContinuousGridWorld(noise=0.0)
    >>> world.step(np.array([[0.5, 0.5], [0.9, 0.5]]), np.array([0, 1]))   # UP, RIGHT
    array([[0.5, 0.7],
           [1. , 0.5]])
    >>> world.reward(np.array([[0.9, 0.85], [0.5, 0.9]]))
    array([1., 0.])
    """

    step_size: float = 0.2
    noise: float = 0.1
    gamma: float = 0.9
    goal_low: float = 0.8

    def __post_init__(self) -> None:
        object.__setattr__(self, "gamma", check_gamma(self.gamma))
        object.__setattr__(self, "noise", check_nonnegative("noise", self.noise))
        object.__setattr__(self, "step_size", check_nonnegative("step_size", self.step_size))
        if not isinstance(self.goal_low, Real) or not 0.0 <= float(self.goal_low) < 1.0:
            raise ValueError(f"goal_low must be in [0, 1), got {self.goal_low!r}")

    n_actions = len(Action)

    @staticmethod
    def _states(states: ArrayLike) -> NDArray[np.float64]:
        s = np.asarray(states, dtype=np.float64)
        if s.ndim != 2 or s.shape[1] != 2:
            raise ValueError(f"states must have shape (n, 2) of (x, y) points, got shape {s.shape}")
        return s

    def step(
        self, states: ArrayLike, actions: ArrayLike, rng: np.random.Generator | int | None = None
    ) -> NDArray[np.float64]:
        """One noisy move of each state; shape (n, 2). ``rng`` draws the noise."""
        s = self._states(states)
        a = check_action_batch(actions, s.shape[0], len(MOVES))
        moved = s + self.step_size * MOVES[a]
        if self.noise > 0:
            moved = moved + np.random.default_rng(rng).uniform(
                -self.noise, self.noise, size=s.shape
            )
        return np.clip(moved, 0.0, 1.0)

    def reward(self, states: ArrayLike) -> NDArray[np.float64]:
        """The true reward: 1 on [goal_low, 1]^2, else 0; shape (n,)."""
        s = self._states(states)
        return np.all(s >= self.goal_low, axis=1).astype(np.float64)

    def sample_states(
        self, n: int, rng: np.random.Generator | int | None = None
    ) -> NDArray[np.float64]:
        """n states from D, the uniform distribution on the square; shape (n, 2)."""
        return np.random.default_rng(rng).uniform(0.0, 1.0, size=(n, 2))

    def discretise(self, n: int = 50) -> ContinuousGridModel:
        """The ``n x n`` cell discretisation as a finite MDP (see the module docstring)."""
        return ContinuousGridModel(self, n)


def _row_pairs(
    px: NDArray[np.float64], py: NDArray[np.float64]
) -> tuple[NDArray[np.int_], NDArray[np.int_], NDArray[np.int_]]:
    """Every pair (x cell, y cell) of non-zeros of the same row of ``px`` and ``py``: the
    support of each row's outer product, without forming it (a row has a few non-zeros of n).

    Returns the row, the x cell and the y cell of each pair, row by row, x cells outer.

    >>> px = np.array([[0.5, 0.5, 0.0], [0.0, 0.0, 1.0]])
    >>> py = np.array([[1.0, 0.0, 0.0], [0.0, 0.2, 0.8]])
    >>> [a.tolist() for a in _row_pairs(px, py)]
    [[0, 0, 1, 1], [0, 1, 2, 2], [0, 0, 1, 2]]
    """
    ix_r, ix_c = np.nonzero(px)  # row-major: sorted by row
    iy_r, iy_c = np.nonzero(py)
    m = px.shape[0]
    y_count = np.bincount(iy_r, minlength=m)
    y_start = np.concatenate([[0], np.cumsum(y_count)[:-1]])
    # Each x non-zero repeated once per y non-zero of its row ...
    x_entry = np.repeat(np.arange(ix_r.size), y_count[ix_r])
    rows = ix_r[x_entry]
    # ... and paired with those y non-zeros in order: k = 0, 1, ... within each repeat.
    block_start = np.repeat(np.cumsum(y_count[ix_r]) - y_count[ix_r], y_count[ix_r])
    y_entry = y_start[rows] + np.arange(rows.size) - block_start
    return rows, ix_c[x_entry], iy_c[y_entry]


@dataclass(frozen=True, eq=False)
class ContinuousGridModel:
    """The ``n x n`` cell model of a :class:`ContinuousGridWorld`.

    Cell ``i * n + j`` is [i/n, (i+1)/n] x [j/n, (j+1)/n]: ``i`` indexes x, ``j`` indexes y, so
    ``values.reshape(n, n)[i, j]`` is the value at x-cell i, y-cell j.

    Examples
    --------
    >>> model = ContinuousGridWorld().discretise(10)
    >>> model.n_states, model.points[:2]
    (100, array([[0.05, 0.05],
           [0.05, 0.15]]))
    >>> model.cell_of(np.array([[0.05, 0.15], [1.0, 1.0]]))
    array([ 1, 99])
    """

    world: ContinuousGridWorld
    n: int = 50

    def __post_init__(self) -> None:
        check_count("n", self.n, 2)

    @property
    def n_states(self) -> int:
        return self.n * self.n

    @cached_property
    def centers(self) -> NDArray[np.float64]:
        """The 1-D cell centres, shape (n,)."""
        return (np.arange(self.n) + 0.5) / self.n

    @cached_property
    def points(self) -> NDArray[np.float64]:
        """The cell centres as states, shape (S, 2)."""
        gx, gy = np.meshgrid(self.centers, self.centers, indexing="ij")
        return np.column_stack([gx.ravel(), gy.ravel()])

    def cell_of(self, states: ArrayLike) -> NDArray[np.int_]:
        """The index of the cell containing each state (points on the right/top edge: last cell)."""
        s = ContinuousGridWorld._states(states)
        ij = np.minimum((s * self.n).astype(np.int_), self.n - 1)
        ij = np.maximum(ij, 0)
        return ij[:, 0] * self.n + ij[:, 1]

    def _axis_probabilities(self, targets: NDArray[np.float64]) -> NDArray[np.float64]:
        """P(next coordinate in cell k) for next = clip(target + U[-h, h], 0, 1); shape (m, n)."""
        h = self.world.noise
        edges = np.arange(self.n + 1) / self.n
        if h == 0:
            cells = np.minimum((np.clip(targets, 0, 1) * self.n).astype(np.int_), self.n - 1)
            return np.eye(self.n)[cells]
        cdf = np.clip((edges[None, :] - (targets[:, None] - h)) / (2 * h), 0.0, 1.0)
        cdf[:, 0] = 0.0  # everything truncated below 0 lands in the first cell
        cdf[:, -1] = 1.0  # and everything above 1 in the last
        return np.diff(cdf, axis=1)

    def successor_matrices(self, states: ArrayLike) -> tuple[sp.csr_matrix, ...]:
        """For each action, the cell distribution of the next state of each state; A CSR (m, S)."""
        s = ContinuousGridWorld._states(states)
        m = s.shape[0]
        out = []
        for move in MOVES:
            target = s + self.world.step_size * move
            px = self._axis_probabilities(target[:, 0])
            py = self._axis_probabilities(target[:, 1])
            rows, x_cols, y_cols = _row_pairs(px, py)
            M = sp.csr_matrix(
                (px[rows, x_cols] * py[rows, y_cols], (rows, x_cols * self.n + y_cols)),
                shape=(m, self.n_states),
            )
            # Rows sum to 1 up to rounding; renormalise so FiniteMDP's 1e-8 check always holds.
            M = sp.diags(1.0 / np.asarray(M.sum(axis=1)).ravel()) @ M
            out.append(sp.csr_matrix(M))
        return tuple(out)

    @cached_property
    def _transitions(self) -> tuple[sp.csr_matrix, ...]:
        return self.successor_matrices(self.points)

    @cached_property
    def true_reward(self) -> NDArray[np.float64]:
        """The true reward at the cell centres, shape (S,)."""
        return self.world.reward(self.points)

    def mdp(self, reward: ArrayLike | None = None) -> FiniteMDP:
        """The sparse finite MDP with a reward on cells (the true reward by default)."""
        R = self.true_reward if reward is None else reward
        return FiniteMDP(self._transitions, R=R, gamma=self.world.gamma)

    def policy_function(self, policy: ArrayLike):
        """The continuous-state policy s -> policy[cell_of(s)] of a cell policy of shape (S,).

        >>> model = ContinuousGridWorld().discretise(2)
        >>> model.policy_function([0, 1, 2, 3])(np.array([[0.9, 0.1], [0.1, 0.9]]))
        array([2, 1])
        >>> model.policy_function([0, 1, 2, 4])
        Traceback (most recent call last):
        ...
        ValueError: policy[3] = 4 is not an action: actions are 0..3
        """
        pol = validate_policy(policy, self.n_states, self.world.n_actions)
        return lambda states: pol[self.cell_of(states)]
