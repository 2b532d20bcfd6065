"""The three LP-IRL algorithms of Ng & Russell (2000)."""

from lpirl_teach.irl.finite import IRLResult, LPSolveError, finite_lp_problem, lp_irl, margin_matrices
from lpirl_teach.irl.large import LargeIRLResult, lp_irl_large, penalty

__all__ = ["IRLResult", "LPSolveError", "finite_lp_problem", "lp_irl", "margin_matrices",
           "LargeIRLResult", "lp_irl_large", "penalty"]
