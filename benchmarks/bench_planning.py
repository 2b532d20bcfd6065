"""Policy evaluation on the sparse models: SuperLU against LAPACK, and what the package picks.

Set-up: the sparse models of the course at several sizes: the continuous grid world's n x n
cell model (its moves reach many cells, so LU fills in) and mountain car's n x n grid (banded:
about 4 entries a row), with a random deterministic policy. Prints, per model, the states, the
entries a row of P_pi, the time of building P_pi (``policy_transition_matrix``), of a sparse
solve (``scipy.sparse.linalg.spsolve``) and of a dense one (``numpy.linalg.solve``) of
(I - gamma P_pi) V = R, which of the two policy evaluation uses (``planning.solves_dense``),
and a policy iteration from action 0, timed whole.

Target: the package's choice is never more than 10% slower than the better of the two, or
takes under 1 ms.

Usage::

    .venv/bin/python benchmarks/bench_planning.py [--sizes 10 20 30 40 45 50] [--repeat 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lpirl_teach.envs.continuous_grid import ContinuousGridWorld
from lpirl_teach.envs.mountain_car import MountainCar
from lpirl_teach.mdp import policy_transition_matrix
from lpirl_teach.planning import policy_iteration, solves_dense


def best_ms(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return 1e3 * min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 20, 30, 40, 45, 50])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(f"{'model':<15} {'n':>3} {'states':>6} {'nnz/row':>7} {'P_pi ms':>8} {'sparse ms':>9} "
          f"{'dense ms':>8}  {'package':<7} {'PI ms':>8} {'PI steps':>8}  within 10%")
    models = [("continuous grid", n, lambda n: ContinuousGridWorld().discretise(n).mdp())
              for n in args.sizes]
    models += [("mountain car", n, lambda n: MountainCar().discretise(n, n).mdp())
               for n in args.sizes]
    for name, n, make in models:
        print(row(name, n, make(n), args.repeat), flush=True)


def row(name: str, n: int, mdp, repeat: int) -> str:
    """One line of the table for one model."""
    S = mdp.n_states
    policy = np.random.default_rng(n).integers(0, mdp.n_actions, S)
    P_pi = policy_transition_matrix(mdp.P, policy)
    A = sp.identity(S, format="csc") - mdp.gamma * sp.csc_matrix(P_pi)
    R = np.asarray(mdp.R, dtype=np.float64)
    build = best_ms(lambda: policy_transition_matrix(mdp.P, policy), repeat)
    sparse = best_ms(lambda: spla.spsolve(A, R), repeat)
    dense = best_ms(lambda: np.linalg.solve(A.toarray(), R), repeat)
    picked = "dense" if solves_dense(P_pi) else "sparse"
    chosen = dense if picked == "dense" else sparse
    start = time.perf_counter()
    steps = policy_iteration(mdp).n_iter
    pi_ms = 1e3 * (time.perf_counter() - start)
    ok = chosen <= 1.1 * min(sparse, dense) or chosen < 1.0
    return (f"{name:<15} {n:>3} {S:>6} {P_pi.nnz / S:>7.1f} {build:>8.2f} {sparse:>9.1f} "
            f"{dense:>8.1f}  {picked:<7} {pi_ms:>8.0f} {steps:>8}  {'yes' if ok else 'NO'}")

if __name__ == "__main__":
    main()
