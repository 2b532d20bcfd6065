"""One run of the trajectory algorithm (Ng & Russell 2000, section 5) at the paper's size, timed.

Set-up: the continuous grid world (step 0.2, uniform noise on [-0.1, 0.1]^2, gamma 0.9), a
15 x 15 array of Gaussians, 5000 rollouts of 30 steps per policy, planning on the 50 x 50
model, 15 iterations. Prints the time of each iteration (LP + planning + the new policy's
rollouts) and of the set-up (model, expert, its rollouts and the random policy's).

Target: the 15 iterations in under 5 minutes.

Usage::

    .venv/bin/python benchmarks/bench_trajectories.py [--iterations 15] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

from lpirl_teach.envs.continuous_grid import ContinuousGridWorld
from lpirl_teach.features import RBFBasis
from lpirl_teach.irl.trajectories import irl_from_trajectories
from lpirl_teach.solver_output import silence_highs_banner

TARGET_S = 300.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=15)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    silence_highs_banner()
    start = time.perf_counter()
    run = irl_from_trajectories(
        ContinuousGridWorld(), RBFBasis.grid_2d((0, 0), (1, 1), (15, 15)),
        n_iterations=args.iterations, n_trajectories=5000, horizon=30, n_grid=50, seed=args.seed,
    )
    total = time.perf_counter() - start
    iterations = sum(h.seconds for h in run.history)
    print(f"{'iteration':>9} {'seconds':>8} {'disagreement':>13} {'true value':>11}")
    print(f"{'random':>9} {'':>8} {run.random_disagreement:13.3f} {run.random_value:11.3f}")
    for h in run.history:
        print(f"{h.iteration:9d} {h.seconds:8.2f} {h.disagreement:13.3f} {h.true_value:11.3f}")
    print(f"\ntrue optimal value {run.optimal_value:.3f}")
    print(f"set-up {total - iterations:.1f} s; {len(run.history)} iterations {iterations:.1f} s "
          f"({iterations / len(run.history):.2f} s per iteration); total {total:.1f} s; "
          f"under 5 min: {iterations < TARGET_S}")


if __name__ == "__main__":
    main()
