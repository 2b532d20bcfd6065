"""Planning: closed-form values, and the three algorithms agreeing on random MDPs."""

import numpy as np
import pytest

from lpirl_teach import (
    FiniteMDP,
    GridWorld,
    greedy_policy,
    optimal_actions,
    policy_evaluation,
    policy_iteration,
    q_values,
    value_iteration,
)
from lpirl_teach.mdp import random_mdp

GAMMAS = [0.0, 0.5, 0.9, 0.99]


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize("p, q", [(0.3, 0.6), (0.0, 1.0), (1.0, 1.0)])
def test_two_state_chain_closed_form(gamma, p, q):
    # One action; leave state 0 with probability p, state 1 with probability q.
    r0, r1 = 1.0, -2.0
    mdp = FiniteMDP([[[1 - p, p], [q, 1 - q]]], R=[r0, r1], gamma=gamma)
    det = (1 - gamma * (1 - p)) * (1 - gamma * (1 - q)) - gamma**2 * p * q
    V0 = ((1 - gamma * (1 - q)) * r0 + gamma * p * r1) / det
    V1 = (gamma * q * r0 + (1 - gamma * (1 - p)) * r1) / det
    np.testing.assert_allclose(policy_evaluation(mdp, [0, 0]), [V0, V1], rtol=1e-12)


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize("seed", range(4))
def test_value_and_policy_iteration_agree(gamma, seed):
    mdp = random_mdp(12, 3, gamma=gamma, seed=seed)
    pi_result = policy_iteration(mdp)
    vi_result = value_iteration(mdp, tol=1e-10)
    # Bellman optimality: V* = max_a Q(a); the evaluated greedy policy attains it.
    np.testing.assert_allclose(q_values(mdp, pi_result.V).max(axis=0), pi_result.V, atol=1e-9)
    np.testing.assert_allclose(vi_result.V, pi_result.V, atol=1e-8)
    np.testing.assert_allclose(policy_evaluation(mdp, vi_result.policy), pi_result.V, atol=1e-8)
    np.testing.assert_allclose(policy_evaluation(mdp, pi_result.policy), pi_result.V, atol=1e-10)


@pytest.mark.parametrize("gamma", GAMMAS)
def test_policy_evaluation_is_the_fixed_point_of_the_bellman_equation(gamma):
    mdp = random_mdp(10, 4, gamma=gamma, seed=7)
    policy = np.arange(10) % 4
    V = policy_evaluation(mdp, policy)
    Q = q_values(mdp, V)
    np.testing.assert_allclose(Q[policy, np.arange(10)], V, atol=1e-10)


def test_value_iteration_history_converges_monotonically_in_error():
    world = GridWorld(n=5)
    result = value_iteration(world.mdp, keep_history=True)
    V_star = policy_iteration(world.mdp).V
    errors = [np.max(np.abs(V - V_star)) for V in result.history]
    assert len(errors) == result.n_iter + 1
    # The Bellman operator is a gamma-contraction: the error shrinks by at least gamma a sweep.
    for before, after in zip(errors, errors[1:], strict=False):
        assert after <= 0.9 * before + 1e-12


def test_sparse_planning_matches_dense():
    world = GridWorld(n=6)
    dense = world.mdp
    sparse = FiniteMDP(world.transition_matrices(), R=world.reward, gamma=world.gamma)
    np.testing.assert_allclose(policy_iteration(sparse).V, policy_iteration(dense).V, atol=1e-10)
    policy = np.arange(world.n_states) % 4
    np.testing.assert_allclose(
        policy_evaluation(sparse, policy), policy_evaluation(dense, policy), atol=1e-10
    )


def test_both_solves_of_a_sparse_model_give_the_bellman_fixed_point():
    """A model that fills in (the continuous grid's moves) is solved dense, a banded one
    (mountain car) sparse; either way V satisfies V = R + gamma P_pi V."""
    import scipy.sparse as sp

    from lpirl_teach.envs.continuous_grid import ContinuousGridWorld
    from lpirl_teach.envs.mountain_car import MountainCar
    from lpirl_teach.planning import solves_dense

    picked = []
    for mdp in (ContinuousGridWorld().discretise(20).mdp(), MountainCar().discretise(20, 20).mdp()):
        policy = np.random.default_rng(0).integers(0, mdp.n_actions, mdp.n_states)
        P_pi = mdp.policy_transitions(policy)
        assert sp.issparse(P_pi)
        picked.append(solves_dense(P_pi))
        V = policy_evaluation(mdp, policy)
        np.testing.assert_allclose(V, mdp.R + mdp.gamma * (P_pi @ V), atol=1e-10)
    assert picked == [True, False]


def test_gridworld_ties_are_reported():
    world = GridWorld(n=5)
    mask = optimal_actions(world.mdp)
    assert mask.shape == (25, 4)
    assert mask.any(axis=1).all()
    assert mask[world.goal_state].all()  # every action at the absorbing goal is the same
    tied = np.flatnonzero(mask.sum(axis=1) > 1)
    assert set(tied) - {world.goal_state}, "the 5 x 5 grid world has tied states besides the goal"
    # every policy that picks tied optimal actions has the optimal value
    V_star = policy_iteration(world.mdp).V
    last_tied = np.array([np.flatnonzero(row)[-1] for row in mask])
    np.testing.assert_allclose(policy_evaluation(world.mdp, last_tied), V_star, atol=1e-9)


def test_greedy_policy_breaks_ties_towards_lowest_action():
    mdp = FiniteMDP([np.eye(2), np.eye(2)], R=[0.0, 1.0], gamma=0.5)
    np.testing.assert_array_equal(greedy_policy(mdp, [0.0, 2.0]), [0, 0])


def test_value_iteration_reports_non_convergence():
    mdp = random_mdp(5, 2, gamma=0.99, seed=0)
    with pytest.raises(RuntimeError, match="did not reach tol"):
        value_iteration(mdp, max_iter=3)


def test_planning_rejects_bad_values():
    mdp = random_mdp(3, 2, seed=0)
    with pytest.raises(ValueError, match=r"V must have shape \(3,\)"):
        q_values(mdp, [1.0, 2.0])
    with pytest.raises(ValueError, match="tol must be a finite number >= 0"):
        optimal_actions(mdp, tol=-1.0)


def test_trajectory_start_must_be_a_state():
    from lpirl_teach.rollouts import sample_trajectories

    mdp = random_mdp(4, 2, seed=0)
    with pytest.raises(TypeError, match="start must be an integer state"):
        sample_trajectories(mdp, [0, 0, 0, 0], 2, 3, start=1.5)
    with pytest.raises(ValueError, match=r"start must be a state in 0..3"):
        sample_trajectories(mdp, [0, 0, 0, 0], 2, 3, start=7)
    trajectories = sample_trajectories(mdp, [0, 0, 0, 0], 5, 3, start=2, seed=1)
    assert (trajectories.states[:, 0] == 2).all()


def test_history_holds_value_functions_for_both_algorithms():
    """PlanningResult.history is one kind of thing: value functions of shape (S,). Policy
    iteration's values never decrease (the policy improvement theorem)."""
    world = GridWorld(n=4, noise=0.2, gamma=0.9)
    pi = policy_iteration(world.mdp, keep_history=True)
    vi = value_iteration(world.mdp, keep_history=True)
    for result in (pi, vi):
        assert all(v.shape == (world.n_states,) and v.dtype == np.float64 for v in result.history)
    assert len(pi.history) == len(pi.policies) == pi.n_iter
    np.testing.assert_array_equal(pi.policies[-1], pi.policy)
    for before, after in zip(pi.history, pi.history[1:], strict=False):
        assert np.all(after >= before - 1e-10)
    np.testing.assert_allclose(pi.history[-1], pi.V)
    assert policy_iteration(world.mdp).history == () and vi.policies == ()
