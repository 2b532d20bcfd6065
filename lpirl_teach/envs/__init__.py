"""Environments: the paper's grid world (finite) and its continuous tasks."""

from lpirl_teach.envs.gridworld import Action, GridWorld

__all__ = ["Action", "GridWorld"]
