"""Reproduce Figure 5 of Ng & Russell (2000) (book/06_irl_trajectories.md) at the paper's size.

The continuous grid world (step 0.2, uniform noise on [-0.1, 0.1]^2, gamma 0.9, reward 1 on
[0.8, 1]^2), a 15 x 15 array of Gaussians, 5000 rollouts of 30 steps per policy, planning on
the 50 x 50 model, 15 LPs per run, 5 runs (seeds 0-4). Prints the fraction of cells where the
fitted reward's optimal policy is not optimal, and its true value averaged over start cells,
per iteration and run (iteration 1 = the random start policy, as we read the paper's figure).

Usage::

    .venv/bin/python scripts/reproduce_trajectories.py [--runs 5] [--figure PATH]

About 20-50 s per run on this machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lpirl_teach.envs.continuous_grid import ContinuousGridWorld
from lpirl_teach.features import RBFBasis
from lpirl_teach.irl.trajectories import irl_from_trajectories
from lpirl_teach.solver_output import silence_highs_banner


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--iterations", type=int, default=15)
    parser.add_argument("--figure", help="save the two curves to this file")
    args = parser.parse_args()
    silence_highs_banner()
    world = ContinuousGridWorld()
    basis = RBFBasis.grid_2d((0, 0), (1, 1), (15, 15))
    runs = []
    for seed in range(args.runs):
        start = time.perf_counter()
        run = irl_from_trajectories(world, basis, n_iterations=args.iterations, n_trajectories=5000,
                                    horizon=30, n_grid=50, seed=seed, progress=True)
        runs.append(run)
        print(f"run {seed}: {time.perf_counter() - start:.1f} s")
    D = np.array([r.curves()[0] for r in runs])
    V = np.array([r.curves()[1] for r in runs])
    print(f"\ntrue optimal value (50 x 50 model, mean over start cells): {runs[0].optimal_value:.3f}")
    print(f"{'iteration':>9} " + " ".join(f"{'dis run' + str(i):>9}" for i in range(len(runs)))
          + " " + " ".join(f"{'val run' + str(i):>9}" for i in range(len(runs))))
    for k in range(D.shape[1]):
        print(f"{k + 1:9d} " + " ".join(f"{d:9.3f}" for d in D[:, k]) + " " + " ".join(f"{v:9.3f}" for v in V[:, k]))
    later = D[:, 1:]
    print(f"\niterations >= 2: disagreement min {later.min():.3f}, median {np.median(later):.3f}, "
          f"max {later.max():.3f}; value min {V[:, 1:].min():.3f}, at the last iteration "
          f"{V[:, -1].min():.3f}-{V[:, -1].max():.3f}")
    if args.figure:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from lpirl_teach.plotting.continuous import plot_trajectory_curves

        plot_trajectory_curves(D, V, optimal_value=runs[0].optimal_value)
        plt.gcf().tight_layout()
        plt.savefig(args.figure, dpi=120)
        print(f"saved {args.figure}")


if __name__ == "__main__":
    main()
