"""Figures of the imitation-learning experiments (``book/03_imitation_learning.md``).

Pure matplotlib: each function takes ``ax=None`` (a new figure) and returns the Axes. They draw
the frozen results of :mod:`lpirl_teach.experiments.imitation`; grid pictures of single
policies and rewards come from :mod:`lpirl_teach.plotting.grid`.
"""

from __future__ import annotations

import matplotlib.pyplot as plt  # noqa: F401  (the examples close their figures with it)
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike

from lpirl_teach.envs.gridworld import GridWorld
from lpirl_teach.experiments.imitation import DemonstrationSweep, TransferResult
from lpirl_teach.plotting._axes import new_axes

__all__ = ["mark_unseen", "plot_demonstration_curves", "plot_transfer"]

_METRICS = {
    "return": ("returns", "true discounted return from the start"),
    "optimal_fraction": ("optimal_fractions", "fraction of states with an optimal action"),
}


#: The size of a new figure when no ``ax`` is given.
FIGSIZE = (6.0, 4.0)


def plot_demonstration_curves(
    sweep: DemonstrationSweep,
    ax: Axes | None = None,
    *,
    metric: str = "return",
    title: str | None = None,
) -> Axes:
    """Each method's score against the number of demonstrations: mean over seeds, min-max band.

    Parameters
    ----------
    sweep : DemonstrationSweep
        From :func:`lpirl_teach.experiments.imitation.demonstration_sweep`.
    ax : Axes, optional
    metric : {"return", "optimal_fraction"}
        The true return (with the optimum as a dashed line), or the fraction of states where
        the policy acts optimally.
    title : str, optional

    Returns
    -------
    Axes
        One line per method (``ax.get_lines()``, labelled with the method's name).

    Examples
    --------
    >>> from lpirl_teach.envs.gridworld import GridWorld
    >>> from lpirl_teach.experiments.imitation import demonstration_sweep
    >>> ax = plot_demonstration_curves(demonstration_sweep(GridWorld(n=3), (1, 4), seeds=(0,)))
    >>> [line.get_label() for line in ax.get_lines()][:2]
    ['BC (table)', 'DAgger (table)']
    >>> plt.close(ax.figure)
    """
    if metric not in _METRICS:
        raise ValueError(f"metric must be one of {tuple(_METRICS)}, got {metric!r}")
    field, ylabel = _METRICS[metric]
    data = getattr(sweep, field)
    ax = new_axes(ax, FIGSIZE)
    n = sweep.n_demonstrations
    markers = "osD^v"
    for i, name in enumerate(sweep.methods):
        mean = data[i].mean(axis=1)
        ax.plot(n, mean, marker=markers[i % len(markers)], label=name)
        ax.fill_between(n, data[i].min(axis=1), data[i].max(axis=1), alpha=0.15)
    if metric == "return":
        ax.axhline(sweep.optimal_return, color="k", linestyle="--", linewidth=1, label="optimum")
    else:
        ax.set_ylim(-0.02, 1.02)
    if n.size > 1 and n.max() / max(n.min(), 1) >= 10:
        ax.set_xscale("log")
    ax.set_xlabel(f"expert demonstrations (trajectories; {sweep.seeds.size} seeds)")
    ax.set_ylabel(ylabel)
    ax.set_title(title or "Imitation against the number of demonstrations")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return ax


def plot_transfer(
    result: TransferResult,
    ax: Axes | None = None,
    *,
    title: str | None = None,
) -> Axes:
    """Each policy's true return before and after the environment changes, as paired bars.

    Parameters
    ----------
    result : TransferResult
        From :func:`lpirl_teach.experiments.imitation.transfer_experiment`.
    ax : Axes, optional
    title : str, optional

    Returns
    -------
    Axes
        Two bar containers (``ax.containers``): "before" and "after", one bar per policy.

    Examples
    --------
    >>> from lpirl_teach.envs.gridworld import GridWorld
    >>> from lpirl_teach.experiments.imitation import transfer_experiment
    >>> result = transfer_experiment(GridWorld(), GridWorld(noise=0.5), l1_penalties=(4.0,))
    >>> ax = plot_transfer(result)
    >>> [len(c) for c in ax.containers] == [len(result.names)] * 2
    True
    >>> plt.close(ax.figure)
    """
    ax = new_axes(ax, (7.0, 0.45 * len(result.names) + 1.5))
    y = np.arange(len(result.names))
    h = 0.38
    ax.barh(y - h / 2, result.returns_before, height=h, label="original world", color="tab:blue")
    ax.barh(y + h / 2, result.returns_after, height=h, label="changed world", color="tab:orange")
    ax.axvline(result.optimal_return_before, color="tab:blue", linestyle="--", linewidth=1,
               label="optimum, original")
    ax.axvline(result.optimal_return_after, color="tab:orange", linestyle=":", linewidth=1.5,
               label="optimum, changed")
    ax.set_yticks(y, labels=list(result.names))
    ax.invert_yaxis()
    ax.set_xlabel("true discounted return from the start")
    ax.set_title(title or "Copied policies against re-planning with the recovered reward")
    # Below the axes: inside, it would cover the bars nearest the optimum, the ones that matter.
    ax.legend(
        fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False
    )
    ax.grid(axis="x", alpha=0.3)
    return ax


def mark_unseen(world: GridWorld, seen: ArrayLike, ax: Axes, *, label: str = "no data") -> Axes:
    """Hatch the cells of a grid picture whose state never appears in the training data.

    Draw it over :func:`lpirl_teach.plotting.grid.plot_policy`: where a tabular clone has no
    data its arrow is only the tie-break of a uniform row, and the hatching says so.

    Parameters
    ----------
    world : GridWorld
    seen : array_like of bool, shape (S,)
        ``LearnedPolicy.seen`` or ``IRLFromDemonstrations.visited``.
    ax : Axes
        A grid picture (x = column, y = row).
    label : str
        Legend entry of the hatching (only added when some cell is unseen).

    Returns
    -------
    Axes

    Examples
    --------
    >>> fig, ax = plt.subplots()
    >>> ax = mark_unseen(GridWorld(n=2), [True, False, False, True], ax)
    >>> len([p for p in ax.patches if p.get_gid() == "unseen"])
    2
    >>> plt.close(fig)
    """
    seen = np.asarray(seen, dtype=bool)
    if seen.shape != (world.n_states,):
        raise ValueError(f"seen must have shape ({world.n_states},), got shape {seen.shape}")
    for k, s in enumerate(np.flatnonzero(~seen)):
        r, c = world.coords(int(s))
        ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, facecolor="none", edgecolor="0.45",
                               hatch="///", linewidth=0, zorder=2.5, gid="unseen",
                               label=label if k == 0 else None))
    if not seen.all():
        ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.12), fontsize="small", frameon=False)
    return ax
