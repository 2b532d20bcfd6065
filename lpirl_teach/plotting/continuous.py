"""Figures of the continuous tasks: mountain car and the continuous grid world.

Pure matplotlib, like :mod:`lpirl_teach.plotting.grid`: every function takes ``ax=None`` (a new
figure is made) or an Axes, and returns what it drew on. Nothing here solves or plans; pass in
what :mod:`lpirl_teach.irl.large` and :mod:`lpirl_teach.irl.trajectories` computed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypedDict

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.typing import LegendLocType
from numpy.typing import ArrayLike

from lpirl_teach.envs.continuous_grid import MOVES
from lpirl_teach.envs.mountain_car import THROTTLE
from lpirl_teach.mdp import validate_policy
from lpirl_teach.plotting._axes import new_axes

__all__ = [
    "PAPER_FIGURE5",
    "plot_basis",
    "plot_car_policy",
    "plot_grid_policy",
    "plot_reward_curve",
    "plot_reward_surface",
    "plot_trajectory_curves",
]

class _PaperLevels(TypedDict):
    disagreement_first: float
    disagreement_later: tuple[float, float]
    value_first: float
    value_later: float


#: The numbers read from Ng & Russell (2000), Figure 5 (5 runs), drawn beside our curves.
PAPER_FIGURE5: _PaperLevels = {
    "disagreement_first": 0.76,
    "disagreement_later": (0.03, 0.12),
    "value_first": 0.4,
    "value_later": 6.65,
}


#: The size of a new figure when no ``ax`` is given.
FIGSIZE = (5.6, 3.6)


def plot_basis(
    x: ArrayLike, features: ArrayLike, ax: Axes | None = None, *, title: str | None = None
) -> Axes:
    """The basis functions phi_i(x) of a 1-D basis; ``features`` (n, d) at points ``x`` (n,)."""
    ax = new_axes(ax, FIGSIZE)
    ax.plot(np.asarray(x), np.asarray(features), lw=1)
    ax.set_xlabel("position x")
    ax.set_ylabel(r"$\phi_i(x)$")
    ax.set_title(title or f"{np.shape(features)[1]} Gaussian basis functions")
    return ax


def plot_reward_curve(
    x: ArrayLike,
    reward: ArrayLike,
    ax: Axes | None = None,
    *,
    true_reward: ArrayLike | None = None,
    title: str | None = None,
    label: str = r"recovered $R(x) = \theta \cdot \phi(x)$",
    xlabel: str = "position x",
    legend_loc: LegendLocType = "best",
) -> Axes:
    """A recovered reward as a function of one coordinate, the true reward on a twin axis.

    Examples
    --------
    >>> ax = plot_reward_curve([0, 1, 2], [0.0, 1.0, 0.5], true_reward=[0, 1, 0])
    >>> ax.get_xlabel()
    'position x'
    >>> plt.close("all")
    """
    ax = new_axes(ax, FIGSIZE)
    ax.plot(np.asarray(x), np.asarray(reward), color="C0", lw=2, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("recovered reward", color="C0")
    ax.axhline(0.0, color="0.7", lw=0.8)
    if true_reward is not None:
        twin = ax.twinx()
        twin.plot(
            np.asarray(x), np.asarray(true_reward), color="C3", lw=1.2, ls="--", label="true reward"
        )
        twin.set_ylabel("true reward", color="C3")
        lines = ax.get_lines()[:1] + twin.get_lines()
        ax.legend(lines, [str(line.get_label()) for line in lines], loc=legend_loc, fontsize=8)
    ax.set_title(title or "Recovered reward")
    return ax


def plot_reward_surface(
    n: int,
    values: ArrayLike,
    ax: Axes | None = None,
    *,
    title: str | None = None,
    cmap: str = "viridis",
    colorbar: bool = True,
    label: str = "reward",
) -> Axes:
    """A per-cell array of the n x n unit-square model as a heat map (x right, y up).

    ``values`` has shape (n * n,), cell ``i * n + j`` = (x-cell i, y-cell j), as in
    :class:`~lpirl_teach.envs.continuous_grid.ContinuousGridModel`.

    Examples
    --------
    >>> ax = plot_reward_surface(3, np.arange(9.0))
    >>> ax.get_ylabel()
    'y'
    >>> plt.close("all")
    """
    v = np.asarray(values, dtype=np.float64)
    if v.shape != (n * n,):
        raise ValueError(f"values must have shape ({n * n},) (one value per cell), got {v.shape}")
    ax = new_axes(ax, (4.6, 4.0))
    im = ax.imshow(v.reshape(n, n).T, origin="lower", extent=(0, 1, 0, 1), cmap=cmap)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title or "Reward on the unit square")
    if colorbar:
        ax.figure.colorbar(im, ax=ax, label=label)
    return ax


def plot_grid_policy(
    n: int, policy: ArrayLike, ax: Axes | None = None, *, every: int = 3, title: str | None = None
) -> Axes:
    """Arrows of a cell policy of the n x n unit-square model (every ``every``-th cell).

    >>> plot_grid_policy(2, [0, 1, 2, 4])
    Traceback (most recent call last):
    ...
    ValueError: policy[3] = 4 is not an action: actions are 0..3
    """
    pol = validate_policy(policy, n * n, len(MOVES))
    ax = new_axes(ax, (4.2, 4.0))
    centers = (np.arange(n) + 0.5) / n
    gx, gy = np.meshgrid(centers, centers, indexing="ij")
    d = MOVES[pol].reshape(n, n, 2)
    sl = (slice(None, None, every), slice(None, None, every))
    ax.quiver(
        gx[sl], gy[sl], d[..., 0][sl], d[..., 1][sl],
        angles="xy", scale=1.6 * n / every, width=0.004,
    )
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title or "Policy")
    return ax


def plot_car_policy(
    positions: ArrayLike,
    velocities: ArrayLike,
    policy: ArrayLike,
    ax: Axes | None = None,
    *,
    title: str | None = None,
) -> Axes:
    """The mountain car's action on its (position, velocity) grid, with a colour bar."""
    p, v = np.asarray(positions), np.asarray(velocities)
    pol = validate_policy(np.asarray(policy), p.size * v.size, THROTTLE.size)
    pol = pol.reshape(p.size, v.size)
    ax = new_axes(ax, (5.2, 3.8))
    cmap = ListedColormap(["C0", "0.85", "C3"])
    im = ax.imshow(
        pol.T, origin="lower", aspect="auto", cmap=cmap, vmin=-0.5, vmax=2.5,
        extent=(p[0], p[-1], v[0], v[-1]), interpolation="nearest",
    )
    bar = ax.figure.colorbar(im, ax=ax, ticks=[0, 1, 2])
    bar.ax.set_yticklabels(["reverse", "coast", "forward"])
    ax.set_xlabel("position x")
    ax.set_ylabel("velocity v")
    ax.set_title(title or "Expert policy")
    return ax


def plot_trajectory_curves(
    disagreements: Sequence[ArrayLike],
    values: Sequence[ArrayLike],
    axes: Sequence[Axes] | None = None,
    *,
    optimal_value: float | None = None,
    paper: bool = True,
) -> tuple[Axes, Axes]:
    """The two panels of the paper's Figure 5, one line per run.

    Parameters
    ----------
    disagreements, values : sequence of array_like, each of shape (K + 1,)
        Per run, from :meth:`~lpirl_teach.irl.trajectories.TrajectoryIRLResult.curves`:
        iteration 1 is the random start policy.
    axes : pair of Axes, optional
    optimal_value : float, optional
        The true optimal value, drawn as a line.
    paper : bool
        Draw the paper's reported levels (:data:`PAPER_FIGURE5`) for comparison.

    Returns
    -------
    (Axes, Axes)

    Examples
    --------
    >>> ax1, ax2 = plot_trajectory_curves([[0.7, 0.1, 0.05]], [[0.5, 6.0, 6.5]], optimal_value=6.6)
    >>> ax1.get_ylabel(), ax2.get_xlabel()
    ('fraction of states where policy is wrong', 'iteration (1: the random start)')
    >>> plt.close("all")
    """
    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    ax1, ax2 = axes
    # strict=False: the runs are the caller's; a shorter list of either draws fewer runs, as before
    for r, (d, v) in enumerate(zip(disagreements, values, strict=False)):
        it = np.arange(1, np.asarray(d).shape[0] + 1)
        ax1.plot(it, d, marker="o", ms=3, lw=1, label=f"run {r + 1}")
        ax2.plot(it, v, marker="o", ms=3, lw=1, label=f"run {r + 1}")
    if paper:
        ref = PAPER_FIGURE5
        lo, hi = ref["disagreement_later"]
        ax1.axhspan(lo, hi, color="0.85", zorder=0, label="paper, iteration >= 2")
        ax1.plot([1], [ref["disagreement_first"]], "k*", ms=10, label="paper, iteration 1")
        ax2.axhline(ref["value_later"], color="0.5", ls=":", label="paper, iteration >= 2")
        ax2.plot([1], [ref["value_first"]], "k*", ms=10, label="paper, iteration 1")
    if optimal_value is not None:
        ax2.axhline(optimal_value, color="k", lw=0.8, ls="--", label="true optimum (ours)")
    ax1.set_xlabel("iteration (1: the random start)")
    ax1.set_ylabel("fraction of states where policy is wrong")
    ax1.set_title("Disagreement with the true optimal policy")
    ax1.set_ylim(0, 1)
    ax2.set_xlabel("iteration (1: the random start)")
    ax2.set_ylabel(r"true value from $s_0 \sim D$")
    ax2.set_title("Value of the fitted reward's optimal policy")
    ax1.legend(fontsize=7, ncol=2)
    ax2.legend(fontsize=7, ncol=2, loc="lower right")
    return ax1, ax2
