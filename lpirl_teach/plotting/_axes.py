"""The one convention of the plotting functions: draw on ``ax``, or on a new figure's axes."""

from __future__ import annotations

import matplotlib.pyplot as plt
from matplotlib.axes import Axes


def new_axes(ax: Axes | None, figsize: tuple[float, float]) -> Axes:
    """``ax`` itself, or the axes of a new pyplot figure of ``figsize`` inches when it is None."""
    if ax is not None:
        return ax
    return plt.figure(figsize=figsize).add_subplot()
