"""Pure matplotlib figures: every function takes ``ax=None`` and returns the Axes it drew on.

One module per family of figures, so that each stays small:
``grid`` (grid-world values, rewards and policies), and the modules added by the later
chapters (continuous tasks, imitation experiments).
"""
