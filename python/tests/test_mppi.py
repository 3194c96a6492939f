"""subdiff.Mppi over Python callables: pytorch_mppi's per-step convention and whole sequences."""

import numpy as np
import pytest

import subdiff

DT = 0.1
GOAL = np.array([1.0, 0.0])


def point_mass(states, actions):
    """[x, y, vx, vy] under an acceleration, batched: [K, 4], [K, 2] -> [K, 4]."""
    position, velocity = states[:, :2], states[:, 2:]
    return np.concatenate([position + DT * velocity, velocity + DT * actions], axis=1)


def running_cost(states, actions):
    return ((states[:, :2] - GOAL) ** 2).sum(axis=1)


def terminal_cost(states):
    return 10.0 * (states[:, 2:] ** 2).sum(axis=1)


def controller(seed=0):
    return subdiff.Mppi(num_samples=200, horizon=20, noise_sigma=[0.5, 0.5], temperature=0.05,
                        u_min=[-1.0, -1.0], u_max=[1.0, 1.0], seed=seed)


def drive(mppi, steps):
    state = np.zeros(4)
    for _ in range(steps):
        action = mppi.command(state, point_mass, running_cost, terminal_cost)
        state = point_mass(state[None], action[None])[0]
    return state


def test_per_step_callables_steer_a_point_mass_to_its_goal():
    mppi = controller()
    state = drive(mppi, 60)
    assert np.hypot(*(state[:2] - GOAL)) < 0.1
    assert mppi.diagnostics["iterations"] == 2
    assert mppi.nominal.shape == (20, 2) and mppi.samples.shape == (200, 20, 2)
    assert mppi.weights.sum() == pytest.approx(1.0)


def test_the_same_seed_gives_the_same_commands_and_reset_restarts_them():
    first, second = controller(seed=4), controller(seed=4)
    np.testing.assert_array_equal(drive(first, 5), drive(second, 5))
    first.reset()
    np.testing.assert_array_equal(drive(first, 5), drive(controller(seed=4), 5))
    assert not np.array_equal(drive(controller(seed=5), 5), drive(controller(seed=4), 5))


def test_whole_sequences_give_the_per_step_commands():
    def rollout_cost(state, controls):
        states = np.repeat(state[None], controls.shape[0], axis=0)
        total = np.zeros(controls.shape[0])
        for t in range(controls.shape[1]):
            states = point_mass(states, controls[:, t])
            total += running_cost(states, controls[:, t])
        return total + terminal_cost(states)

    per_step, sequences = controller(), controller()
    state = np.array([0.2, -0.1, 0.0, 0.3])
    for _ in range(3):
        np.testing.assert_allclose(sequences.command_rollouts(state, rollout_cost),
                                   per_step.command(state, point_mass, running_cost, terminal_cost))


def test_a_diagonal_covariance_matrix_is_its_diagonal():
    vector = subdiff.Mppi(noise_sigma=[0.001, 0.002, 0.003])
    matrix = subdiff.Mppi(noise_sigma=np.diag([0.001, 0.002, 0.003]))
    cost = lambda state, controls: (controls ** 2).sum(axis=(1, 2))
    np.testing.assert_array_equal(vector.command_rollouts(None, cost), matrix.command_rollouts(None, cost))
    with pytest.raises(ValueError, match="diagonal"):
        subdiff.Mppi(noise_sigma=[[0.001, 0.0005], [0.0005, 0.001]])


def test_the_paper_defaults_bound_a_3d_control():
    mppi = subdiff.Mppi()
    action = mppi.command_rollouts(None, lambda state, controls: -controls[:, :, 0].sum(axis=1))
    assert action.shape == (3,) and 0.0 < action[0] <= 0.02
    assert "num_samples=80, horizon=10" in repr(mppi)


def test_a_callables_exception_comes_back_unchanged():
    def dynamics(states, actions):
        raise KeyError("no such joint")

    with pytest.raises(KeyError, match="no such joint"):
        controller().command(np.zeros(4), dynamics, running_cost)


def test_callables_returning_the_wrong_shapes_are_named():
    with pytest.raises(ValueError, match=r"dynamics returned states of shape \[200, 3\], expected \[K, nx\] = \[200, 4\]"):
        controller().command(np.zeros(4), lambda s, a: s[:, :3], running_cost)
    with pytest.raises(ValueError, match="running_cost returned 1 costs, expected K = 200"):
        controller().command(np.zeros(4), point_mass, lambda s, a: np.zeros(1))
    with pytest.raises(ValueError, match="temperature must be positive"):
        subdiff.Mppi(temperature=0.0)


def test_all_infeasible_samples_is_an_error():
    with pytest.raises(RuntimeError, match="all 80 sampled control sequences have a non-finite cost"):
        subdiff.Mppi().command_rollouts(None, lambda state, controls: np.full(controls.shape[0], np.inf))
