"""The Gymnasium environments: Gymnasium's own checker, the goal rules, rewards, limits, frames."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import subdiff

ENV_IDS = ["subdiff/Rope-v0", "subdiff/Notebook-v0"]


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasiums_checker_passes_with_warnings_as_errors(env_id):
    env = gymnasium.make(env_id)
    try:
        check_env(env.unwrapped)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_seed_draws_one_goal_reached_by_simulation(env_id):
    env = gymnasium.make(env_id).unwrapped
    first, _ = env.reset(seed=11)
    again, _ = env.reset(seed=11)
    other, info = env.reset(seed=12)
    np.testing.assert_array_equal(first["desired_goal"], again["desired_goal"])
    np.testing.assert_array_equal(first["observation"], again["observation"])
    assert not np.array_equal(first["desired_goal"], other["desired_goal"])
    k = env.task.num_keypoints
    assert first["observation"].shape == (3 * k + 3,) and first["desired_goal"].shape == (3 * k,)
    np.testing.assert_array_equal(first["observation"][: 3 * k], first["achieved_goal"])
    assert info["distance_cm"] > 2.0 and not info["is_success"]


def test_a_test_pair_loads_its_start_and_goal():
    env = gymnasium.make("subdiff/Rope-v0").unwrapped
    observation, info = env.reset(options={"pair": "circle"})
    pair = subdiff.Task("rope").pair("circle")
    np.testing.assert_array_equal(observation["desired_goal"], pair["goal"].reshape(-1))
    assert info["distance_cm"] == pytest.approx(91.4, abs=0.1)  # docs/results.md's start distance
    with pytest.raises(ValueError, match="no pair `square`"):
        env.reset(options={"pair": "square"})


def test_rewards_are_minus_the_stacked_distance_in_metres_batched_too():
    env = gymnasium.make("subdiff/Rope-v0").unwrapped
    observation, _ = env.reset(options={"pair": "circle"})
    _, reward, terminated, truncated, info = env.step(np.array([0.01, 0.0, 0.0]))
    assert reward == pytest.approx(-info["distance_cm"] / 100.0)
    assert not terminated and not truncated
    achieved = np.random.default_rng(0).normal(size=(4, 5, 30))
    desired = np.zeros((4, 5, 30))
    rewards = env.compute_reward(achieved, desired, {})
    assert rewards.shape == (4, 5)
    np.testing.assert_allclose(rewards, -np.linalg.norm(achieved, axis=-1))


def test_episodes_end_at_the_goal_or_the_limit():
    env = gymnasium.make("subdiff/Rope-v0").unwrapped
    env.reset(seed=3)
    for step in range(1, env.task.episode_limit + 1):
        _, _, terminated, truncated, _ = env.step(np.zeros(3))
        assert not terminated and truncated == (step == env.task.episode_limit)
    lenient = gymnasium.make("subdiff/Rope-v0", success_threshold=5.0).unwrapped
    lenient.reset(seed=3)
    assert lenient.step(np.zeros(3))[2]


def test_an_action_that_is_not_three_finite_values_is_refused():
    env = gymnasium.make("subdiff/Rope-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="3 finite gripper displacements"):
        env.step(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="3 finite gripper displacements"):
        env.step(np.zeros(2))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rgb_array_frames_show_the_scene_and_follow_the_state(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array", width=160, height=120)
    try:
        env.reset(seed=5)
        before = env.render()
        assert before.shape == (120, 160, 3) and before.dtype == np.uint8
        assert before.std() > 10 and len(np.unique(before.reshape(-1, 3), axis=0)) > 50
        for _ in range(20):
            env.step(np.array([0.0, 0.02, 0.01]))
        assert np.abs(env.render().astype(int) - before).sum() > 0
    finally:
        env.close()


def test_a_missing_gl_library_is_one_error_that_names_the_package(monkeypatch):
    class NullFunctionError(Exception):
        """PyOpenGL's, on a machine without libOSMesa, at the context's first call."""

    class Context:
        def __init__(self, width, height):
            raise NullFunctionError("Attempt to call an undefined function OSMesaCreateContextExt")

    class Backend:
        GLContext = Context

    from subdiff import envs

    env = gymnasium.make("subdiff/Rope-v0", render_mode="rgb_array", width=32, height=24)
    try:
        env.reset(seed=0)
        monkeypatch.setenv("MUJOCO_GL", "osmesa")
        # Only the backend's import stands in: gymnasium imports through importlib too.
        real = envs.importlib.import_module
        monkeypatch.setattr(envs.importlib, "import_module",
                            lambda name: Backend if name == "mujoco.osmesa" else real(name))
        with pytest.raises(RuntimeError, match="apt install libosmesa6") as raised:
            env.render()
        assert "NullFunctionError" in str(raised.value) and "OSMesaCreateContextExt" in str(raised.value)
    finally:
        env.close()
