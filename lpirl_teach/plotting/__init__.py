"""Pure matplotlib figures: every function takes ``ax=None`` and returns the Axes it drew on.

One module per family of figures, so that each stays small:
``grid`` (grid-world values, rewards and policies), and the modules added by the later
chapters (continuous tasks, imitation experiments).
"""

from lpirl_teach.plotting.grid import (
    lambda_sweep_animation,
    plot_lambda_sweep,
    plot_policy,
    plot_reward,
    plot_values,
)

__all__ = [
    "lambda_sweep_animation",
    "plot_lambda_sweep",
    "plot_policy",
    "plot_reward",
    "plot_values",
]
