"""FiniteMDP and GridWorld: validation messages and the model's invariants."""

import numpy as np
import pytest
import scipy.sparse as sp

from lpirl_teach import Action, FiniteMDP, GridWorld, lp_irl
from lpirl_teach.mdp import random_mdp

# --- validation: each bad input raises the named error with an actionable message ----------


@pytest.mark.parametrize(
    "P, error, message",
    [
        (np.ones((2, 2)), ValueError, r"P must have shape \(A, S, S\)"),
        (np.ones((1, 2, 3)) / 3, ValueError, r"P must have shape \(A, S, S\)"),
        (np.zeros((0, 2, 2)), ValueError, "at least one action"),
        ([[[0.5, np.nan], [0.0, 1.0]]], ValueError, r"P\[0\] row 0 contains NaN or inf"),
        (
            [[[1.0, 0.0], [0.0, 1.0]], [[1.5, -0.5], [0.0, 1.0]]],
            ValueError,
            r"P\[1\] row 0 has a negative probability -0.5",
        ),
        (
            [[[1.0, 0.0], [0.0, 1.0]], [[0.5, 0.5], [0.2, 0.77]]],
            ValueError,
            r"P\[1\] row 1 sums to 0.970, not 1",
        ),
        ("not a matrix", TypeError, "P must be an array"),
        (sp.identity(2), TypeError, "not a single sparse matrix"),
    ],
)
def test_bad_transitions_are_named(P, error, message):
    with pytest.raises(error, match=message):
        FiniteMDP(P, gamma=0.9)


def test_sparse_transitions_are_validated_too():
    bad = (sp.csr_matrix(np.eye(2)), sp.csr_matrix([[0.5, 0.4], [0.0, 1.0]]))
    with pytest.raises(ValueError, match=r"P\[1\] row 0 sums to 0.900, not 1"):
        FiniteMDP(bad, gamma=0.9)


@pytest.mark.parametrize("gamma", [1.0, -0.1, 1.5, float("nan")])
def test_gamma_outside_unit_interval(switch, gamma):
    with pytest.raises(ValueError, match=r"gamma must be in \[0, 1\)"):
        FiniteMDP(switch, gamma=gamma)


def test_gamma_of_wrong_type(switch):
    with pytest.raises(TypeError, match="gamma must be a real number"):
        FiniteMDP(switch, gamma="0.9")


@pytest.mark.parametrize(
    "policy, error, message",
    [
        ([0, 1, 0], ValueError, r"policy must have shape \(2,\)"),
        ([0.0, 1.0], TypeError, "policy must hold integer action indices"),
        ([0, 2], ValueError, r"policy\[1\] = 2 is not an action: actions are 0..1"),
        ([-1, 0], ValueError, r"policy\[0\] = -1 is not an action"),
    ],
)
def test_bad_policies_never_raise_index_errors(switch, policy, error, message):
    mdp = FiniteMDP(switch, gamma=0.5)
    with pytest.raises(error, match=message):
        mdp.check_policy(policy)
    with pytest.raises(error, match=message):
        lp_irl(switch, policy, 0.5)


def test_reward_shape_checked(switch):
    with pytest.raises(ValueError, match=r"R must have shape \(2,\)"):
        FiniteMDP(switch, R=[1.0, 2.0, 3.0], gamma=0.5)


def test_initial_must_be_a_distribution(switch):
    with pytest.raises(ValueError, match="initial must be a probability distribution"):
        FiniteMDP(switch, gamma=0.5, initial=[0.7, 0.7])


def test_mdp_is_immutable(switch):
    mdp = FiniteMDP(switch, R=[0.0, 1.0], gamma=0.5)
    with pytest.raises(ValueError):
        mdp.P[0, 0, 0] = 0.5
    with pytest.raises(ValueError):
        mdp.R[0] = 3.0


# --- P_pi: row s comes from P_{pi(s)} -------------------------------------------------------


def test_policy_transitions_take_each_row_from_its_own_action():
    mdp = random_mdp(6, 3, seed=1)
    policy = np.array([0, 1, 2, 2, 1, 0])
    P_pi = mdp.policy_transitions(policy)
    for s, a in enumerate(policy):
        np.testing.assert_array_equal(P_pi[s], mdp.P[a][s])


def test_sparse_and_dense_policy_transitions_agree():
    world = GridWorld(n=6)
    mats = world.transition_matrices()
    policy = np.arange(world.n_states) % 4
    dense = FiniteMDP(np.stack([m.toarray() for m in mats]), gamma=0.9).policy_transitions(policy)
    sparse = FiniteMDP(mats, gamma=0.9).policy_transitions(policy)
    assert sp.isspmatrix_csr(sparse) and sparse.shape == dense.shape
    np.testing.assert_array_equal(sparse.toarray(), dense)  # rows copied, not computed


# --- the grid world --------------------------------------------------------------------------


@pytest.mark.parametrize("noise_mode", ["uniform", "others"])
@pytest.mark.parametrize("absorbing_goal", [True, False])
def test_gridworld_rows_are_distributions(noise_mode, absorbing_goal):
    world = GridWorld(n=5, noise_mode=noise_mode, absorbing_goal=absorbing_goal)
    P = world.mdp.P
    np.testing.assert_allclose(P.sum(axis=2), 1.0)
    assert np.all(P >= 0)


def test_gridworld_noise_conventions():
    centre = GridWorld(n=5).state(2, 2)
    up = GridWorld(n=5).state(1, 2)
    uniform = GridWorld(n=5, noise=0.3, noise_mode="uniform").mdp.P
    others = GridWorld(n=5, noise=0.3, noise_mode="others").mdp.P
    assert uniform[Action.UP, centre, up] == pytest.approx(0.7 + 0.3 / 4)
    assert others[Action.UP, centre, up] == pytest.approx(0.7)
    # each other direction gets noise/4 or noise/3
    left = GridWorld(n=5).state(2, 1)
    assert uniform[Action.UP, centre, left] == pytest.approx(0.075)
    assert others[Action.UP, centre, left] == pytest.approx(0.1)


def test_moves_off_the_grid_stay_put():
    world = GridWorld(n=5, noise=0.0)
    corner = world.state(4, 0)
    assert world.mdp.P[Action.LEFT, corner, corner] == 1.0
    assert world.mdp.P[Action.DOWN, corner, corner] == 1.0
    assert world.mdp.P[Action.UP, corner, world.state(3, 0)] == 1.0


def test_absorbing_goal_keeps_the_agent():
    world = GridWorld(n=5, absorbing_goal=True)
    g = world.goal_state
    for a in Action:
        assert world.mdp.P[a, g, g] == 1.0
    leaving = GridWorld(n=5, absorbing_goal=False)
    assert leaving.mdp.P[Action.LEFT, g, g] < 1.0


def test_state_coordinates_round_trip_and_paper_layout():
    world = GridWorld(n=7)
    for s in range(world.n_states):
        assert world.state(*world.coords(s)) == s
    assert world.coords(world.goal_state) == (0, 6)  # upper right
    assert world.coords(world.start_state) == (6, 0)  # lower left
    assert world.reward.sum() == 1.0 and world.reward[world.goal_state] == 1.0
    assert world.mdp.initial[world.start_state] == 1.0


def test_walls_block_moves():
    world = GridWorld(n=3, noise=0.0, walls=[(1, 1)])
    assert world.mdp.P[Action.RIGHT, world.state(1, 0), world.state(1, 0)] == 1.0


def test_large_gridworld_is_sparse():
    world = GridWorld(n=40)
    assert world.mdp.is_sparse
    assert all(sp.issparse(m) for m in world.mdp.P)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"n": 0}, "n must be at least 1"),
        ({"noise": 1.5}, r"noise must be a probability in \[0, 1\], got 1.5"),
        ({"goal": (5, 0)}, r"goal=\(5, 0\) is outside the 5 x 5 grid"),
        ({"noise_mode": "gaussian"}, "noise_mode must be one of"),
        ({"gamma": 1.0}, r"gamma must be in \[0, 1\)"),
    ],
)
def test_gridworld_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        GridWorld(**kwargs)


def test_random_mdp_is_valid_and_seeded():
    a = random_mdp(5, 3, seed=4, density=0.4)
    b = random_mdp(5, 3, seed=4, density=0.4)
    np.testing.assert_array_equal(a.P, b.P)
    np.testing.assert_allclose(a.P.sum(axis=2), 1.0)
    assert (a.P == 0).any()


@pytest.mark.parametrize(
    "value, error, message",
    [
        (5.0, TypeError, r"n must be an integer from 1 to 32, got 5.0 \(a float\)"),
        (True, TypeError, r"got True \(a bool\)"),
        ("5", TypeError, r"got '5' \(a str\)"),
        (0, ValueError, r"n must be an integer from 1 to 32, got 0"),
        (33, ValueError, r"got 33$"),
    ],
)
def test_check_int_range_has_one_behaviour(value, error, message):
    from lpirl_teach.mdp import check_int_range

    with pytest.raises(error, match=message):
        check_int_range("n", value, 1, 32)


def test_check_int_range_accepts_numpy_integers_and_check_count_is_it_unbounded():
    from lpirl_teach.mdp import check_count, check_int_range

    assert check_int_range("n", np.int64(7), 1, 32) == 7
    assert type(check_int_range("n", np.int32(7), 1, 32)) is int
    assert check_count("n", 10**9) == 10**9
    with pytest.raises(TypeError, match=r"must be an integer >= 1, got 2.0"):
        check_count("n", 2.0)
