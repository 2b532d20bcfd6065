"""Grid-world figures: the right marks in the right cells, and the lambda sweep helper."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from lpirl_teach.envs.gridworld import Action, GridWorld
from lpirl_teach.irl.finite import lambda_sweep, lp_irl
from lpirl_teach.planning import optimal_actions, policy_iteration
from lpirl_teach.plotting.grid import (
    heat_map,
    lambda_sweep_animation,
    plot_lambda_sweep,
    plot_policy,
    plot_reward,
    plot_values,
)

pytestmark = pytest.mark.usefixtures("close_figures")


def _quiver(ax, gid):
    found = [c for c in ax.collections if c.get_gid() == gid]
    return found[0] if found else None


def _arrow_cells_and_actions(world, q):
    """Map each arrow of a Quiver back to (state, action) through its tail and direction."""
    out = set()
    for (x, y), u, v in zip(q.get_offsets(), q.U, q.V, strict=True):
        s = world.state(int(round(y)), int(round(x)))
        direction = (int(np.sign(round(v, 6))), int(np.sign(round(u, 6))))
        action = next(a for a in Action if a.delta == direction)
        out.add((s, int(action)))
    return out


@pytest.mark.parametrize("goal", [(0, 4), (3, 1), (4, 4)])
def test_values_heat_map_puts_the_goal_where_the_world_has_it(goal):
    world = GridWorld(n=5, goal=goal)
    ax = plot_values(world, world.reward, title="true reward")
    image = np.asarray(heat_map(ax).get_array())
    assert image.shape == (5, 5)
    assert tuple(int(i) for i in np.unravel_index(np.argmax(image), image.shape)) == goal
    # row 0 at the top: the y axis runs downwards
    bottom, top = ax.get_ylim()
    assert bottom > top
    assert ax.get_xlabel() == "column" and ax.get_ylabel() == "row"
    assert ax.get_title() == "true reward"
    assert len(ax.figure.axes) == 2  # the grid and its colour bar
    texts = [t.get_text() for t in ax.texts]
    assert texts.count("1.00") == 1 and texts.count("0.00") == 24


def test_values_without_colorbar_or_annotations():
    world = GridWorld(n=4)
    ax = plot_values(world, np.arange(16.0), colorbar=False, annotate=False)
    assert len(ax.figure.axes) == 1
    assert [t.get_text() for t in ax.texts] == ["G"]
    # state s = row * n + col lands at image[row, col]
    image = np.asarray(heat_map(ax).get_array())
    assert image[2, 3] == world.state(2, 3)


def test_policy_arrows_point_where_the_policy_says():
    world = GridWorld(n=5, walls=[(2, 2)])
    rng = np.random.default_rng(0)
    policy = rng.integers(0, 4, size=world.n_states)
    ax = plot_policy(world, policy)
    q = _quiver(ax, "policy")
    drawn = [s for s in range(world.n_states) if s != world.goal_state and s != world.state(2, 2)]
    assert q.N == len(drawn) == 23
    assert _arrow_cells_and_actions(world, q) == {(s, int(policy[s])) for s in drawn}
    assert _quiver(ax, "tied") is None and _quiver(ax, "suboptimal") is None
    assert any(p.get_gid() == "wall" for p in ax.patches)


def test_policy_with_ties_draws_every_optimal_action_and_flags_suboptimal_cells():
    world = GridWorld(n=5)
    mdp = world.mdp
    result = policy_iteration(mdp)
    mask = optimal_actions(mdp, result.V)
    ax = plot_policy(world, result.policy, optimal_mask=mask)
    not_goal = np.arange(world.n_states) != world.goal_state
    n_tied = int(mask[not_goal].sum() - not_goal.sum())
    assert n_tied == 4  # the 4 tied states of the 5 x 5 grid, one extra action each
    assert _quiver(ax, "tied").N == n_tied
    assert _quiver(ax, "policy").N == 24 and _quiver(ax, "suboptimal") is None

    # An always-UP policy is wrong wherever UP is not optimal: those cells are flagged.
    up = np.zeros(world.n_states, dtype=int)
    ax = plot_policy(world, up, optimal_mask=mask)
    wrong = {s for s in range(world.n_states) if s != world.goal_state and not mask[s, 0]}
    assert wrong  # UP is not optimal in the top row, for one
    assert {s for s, _ in _arrow_cells_and_actions(world, _quiver(ax, "suboptimal"))} == wrong
    assert _quiver(ax, "policy").N + _quiver(ax, "suboptimal").N == 24
    assert sum(p.get_gid() == "suboptimal-cell" for p in ax.patches) == len(wrong)


def test_policy_rejects_a_mask_of_the_wrong_shape():
    world = GridWorld(n=3)
    with pytest.raises(ValueError, match=r"optimal_mask must have shape \(9, 4\)"):
        plot_policy(world, np.zeros(9, dtype=int), optimal_mask=np.ones((4, 9), dtype=bool))
    with pytest.raises(ValueError, match="policy must have shape"):
        plot_policy(world, np.zeros(8, dtype=int))
    with pytest.raises(TypeError, match="world must be a GridWorld"):
        plot_values(world.mdp, np.zeros(9))


def test_reward_bars_one_per_cell_with_the_right_heights(monkeypatch):
    from mpl_toolkits.mplot3d import Axes3D

    world = GridWorld(n=5, goal=(1, 3))
    calls = []
    original = Axes3D.bar3d

    def spy(self, x, y, z, dx, dy, dz, *args, **kwargs):
        calls.append((np.asarray(x), np.asarray(y), np.asarray(z), np.asarray(dz)))
        return original(self, x, y, z, dx, dy, dz, *args, **kwargs)

    monkeypatch.setattr(Axes3D, "bar3d", spy)
    reward = world.reward - 0.5 * (np.arange(25) == world.state(4, 0))
    ax = plot_reward(world, reward, plt.figure().add_subplot(projection="3d"), title="R")
    assert ax.name == "3d" and ax.get_zlabel() == "reward" and ax.get_title() == "R"
    assert len(ax.figure.axes) == 1  # the z axis is the scale: no colour bar beside it
    (x, y, z, dz), = calls
    assert x.size == 25
    # bar centres (x = column, y = row) and signed heights give back the reward per cell
    heights = np.where(z < 0, z, dz)
    cols, rows = np.round(x + 0.35).astype(int), np.round(y + 0.35).astype(int)
    drawn = {(int(r), int(c)): float(h) for r, c, h in zip(rows, cols, heights, strict=True)}
    assert drawn[(1, 3)] == 1.0 and drawn[(4, 0)] == -0.5
    assert sum(abs(h) for h in drawn.values()) == 1.5


def test_reward_heat_map_by_default_centred_on_zero_with_one_colour_bar():
    world = GridWorld(n=3)
    reward = np.where(np.arange(9) == world.goal_state, 1.0, 0.0) - 0.25 * (np.arange(9) == 0)
    _, ax = plt.subplots()
    assert plot_reward(world, reward, ax) is ax
    image = heat_map(ax)
    np.testing.assert_allclose(image.get_clim(), (-1.0, 1.0))  # the sign reads from the colour
    np.testing.assert_allclose(image.get_array(), world.grid(reward))
    assert len(ax.figure.axes) == 2  # the panel and its one colour bar
    assert "-0.25" in [t.get_text() for t in ax.texts]
    _, ax3 = plt.subplots(subplot_kw={"projection": "3d"})
    assert plot_reward(world, world.reward, ax3) is ax3


def test_lambda_sweep_plot_marks_the_collapse_and_the_current_lambda():
    lambdas = [0.0, 1.0, 2.0, 3.0]
    rewards = [[1.0, -1.0, 0.5], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    ax = plot_lambda_sweep(lambdas, rewards, current=1.0, true_reward=[1.0, 0.0, 0.0])
    lines = ax.get_lines()
    np.testing.assert_allclose(lines[0].get_ydata(), [2.5, 1.0, 0.0, 0.0])  # ||R||_1
    np.testing.assert_allclose(lines[1].get_ydata(), [1.5, 0.0, 1.0, 1.0])  # ||R - R_true||_1
    vertical = [ln.get_xdata()[0] for ln in lines[2:]]
    assert vertical == [2.0, 1.0]  # collapse at lambda = 2, then the current lambda
    count = [a for a in ax.figure.axes if a is not ax][0]
    np.testing.assert_array_equal(count.get_lines()[0].get_ydata(), [3, 1, 0, 0])
    assert count.get_shared_x_axes().joined(ax, count)  # two panels, one lambda axis, no twin y
    assert ax.get_ylabel() and count.get_xlabel() and count.get_ylabel() == "non-zero\nstates"
    # the legend is outside the panel: it covers no curve
    fig = ax.figure
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    assert legend.x0 >= ax.get_window_extent().x1
    # an exact collapse point given by the caller replaces the sweep's grid point
    ax = plot_lambda_sweep(lambdas, rewards, collapse=1.5)
    assert [ln.get_xdata()[0] for ln in ax.get_lines()[1:]] == [1.5]
    with pytest.raises(ValueError, match=r"rewards must have shape \(4, S\)"):
        plot_lambda_sweep(lambdas, rewards[:3])
    with pytest.raises(ValueError, match="sorted"):
        plot_lambda_sweep([1.0, 0.0], [[0.0], [0.0]])


def test_lambda_sweep_matches_lp_irl_and_collapses_on_the_grid():
    world = GridWorld(n=3)
    policy = policy_iteration(world.mdp).policy
    lambdas = np.array([0.0, 2.0, 50.0])
    rewards = lambda_sweep(world.mdp, policy, lambdas)
    assert rewards.shape == (3, 9)
    np.testing.assert_allclose(
        rewards[1], lp_irl(world.mdp, policy, l1_penalty=2.0).reward, atol=1e-7
    )
    np.testing.assert_allclose(rewards[2], 0.0, atol=1e-7)
    with pytest.raises(ValueError, match="lambdas"):
        lambda_sweep(world.mdp, policy, [0.0, -1.0])
    with pytest.raises(ValueError, match="non-empty 1-D"):
        lambda_sweep(world.mdp, policy, [])


def test_animation_has_one_frame_per_lambda_and_renders_statically():
    world = GridWorld(n=3)
    lambdas = [0.0, 1.0, 2.0]
    rewards = np.zeros((3, 9))
    rewards[0, :] = 0.3
    rewards[1, world.goal_state] = 1.0
    anim = lambda_sweep_animation(world, lambdas, rewards, interval=100)
    fig = anim._fig
    assert fig.dpi >= 100
    with pytest.raises(ValueError, match="dpi must be an integer >= 100"):
        lambda_sweep_animation(world, lambdas, rewards, dpi=60)
    image = heat_map(fig.axes[0])
    anim._func(1)
    frame = np.asarray(image.get_array())
    assert tuple(int(i) for i in np.unravel_index(np.argmax(frame), frame.shape)) == world.goal
    assert "1 non-zero" in fig.axes[0].get_title()
    sweep = next(a for a in fig.axes if a.get_legend() is not None)
    legend = [t.get_text() for t in sweep.get_legend().get_texts()]
    assert r"current $\lambda$" in legend  # the moving line's label names no fixed value
    np.testing.assert_allclose(sweep.get_lines()[-1].get_xdata(), [1.0, 1.0])
    html = anim.to_jshtml()
    assert html.count("frames[") >= 3
    with pytest.raises(ValueError, match="one column per state"):
        lambda_sweep_animation(world, lambdas, np.zeros((3, 4)))
