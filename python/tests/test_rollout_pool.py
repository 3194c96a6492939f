"""subdiff.RolloutPool against the mujoco package's own mj_step, and its refusals."""

import threading

import mujoco
import numpy as np
import pytest

import subdiff
from conftest import get_state, keypoint_sites, reference_step

SUBSTEPS = 5


def moving_rope(rope_xml, steps=15):
    """The rope model and data after a few control steps, so that it is in motion."""
    model = mujoco.MjModel.from_xml_path(rope_xml)
    data = mujoco.MjData(model)
    for t in range(steps):
        reference_step(model, data, [0.015 * np.cos(0.4 * t), 0.015 * np.sin(0.4 * t), 0.004], SUBSTEPS)
    return model, data


def test_subdiff_and_mujoco_share_one_library():
    mapped = {line.split()[-1] for line in open("/proc/self/maps") if "libmujoco" in line}
    assert mapped == {str(subdiff.MUJOCO_LIBRARY)}
    assert subdiff.mujoco_version() == mujoco.mj_versionString() == subdiff.MUJOCO_VERSION


def test_rollouts_equal_mj_step_bit_for_bit(rope_xml):
    model, data = moving_rope(rope_xml)
    start = get_state(model, data)
    rng = np.random.default_rng(7)
    controls = rng.normal(scale=0.012, size=(6, 8, 3))
    controls[0, 0] = [0.05, 0.0, 0.0]  # longer than the bound: clamped alike on both sides
    pool = subdiff.RolloutPool(rope_xml, threads=2, substeps=SUBSTEPS)
    keypoints = pool.rollout(start, controls)
    assert keypoints.shape == (6, 8, pool.num_keypoints, 3)
    sites = keypoint_sites(model)
    for k in range(controls.shape[0]):
        mujoco.mj_setState(model, data, start, mujoco.mjtState.mjSTATE_INTEGRATION)
        for t in range(controls.shape[1]):
            reference_step(model, data, controls[k, t], SUBSTEPS)
            np.testing.assert_array_equal(keypoints[k, t], data.site_xpos[sites], err_msg=f"rollout {k} step {t}")


def test_thread_counts_give_the_same_bits(rope_xml):
    model, data = moving_rope(rope_xml)
    controls = np.random.default_rng(3).normal(scale=0.01, size=(5, 4, 3))
    one = subdiff.RolloutPool(rope_xml, threads=1, substeps=SUBSTEPS).rollout(get_state(model, data), controls)
    two = subdiff.RolloutPool(rope_xml, threads=2, substeps=SUBSTEPS).rollout(get_state(model, data), controls)
    np.testing.assert_array_equal(one, two)


def test_the_gil_is_released_while_the_pool_runs(rope_xml):
    model, data = moving_rope(rope_xml, steps=0)
    pool = subdiff.RolloutPool(rope_xml, threads=1, substeps=SUBSTEPS)
    controls = np.full((200, 20, 3), 0.005)
    done = threading.Event()
    worker = threading.Thread(target=lambda: (pool.rollout(get_state(model, data), controls), done.set()))
    ticks = 0
    worker.start()
    while not done.is_set():
        ticks += 1  # Python code running beside the rollout: only possible without the GIL
    worker.join()
    assert ticks > 10_000


def test_bad_input_is_one_clear_error(rope_xml, tmp_path):
    model, data = moving_rope(rope_xml, steps=0)
    pool = subdiff.RolloutPool(rope_xml, threads=1)
    state = get_state(model, data)
    with pytest.raises(ValueError, match=r"state \(mjSTATE_INTEGRATION\) has 210 values, expected 211"):
        pool.rollout(state[:-1], np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match="value 4 is NaN"):
        pool.rollout(np.where(np.arange(state.size) == 4, np.nan, state), np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match=r"shape \[K, H, 3\]"):
        pool.rollout(state, np.zeros((2, 3, 2)))
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body name='gripper'>")
    with pytest.raises(ValueError, match="broken.xml"):
        subdiff.RolloutPool(str(broken))
    with pytest.raises(ValueError, match="broken.xml"):
        subdiff.RolloutPool(broken)  # an os.PathLike is always a path
    with pytest.raises(ValueError, match="no-such-dir/<model>.xml"):
        subdiff.RolloutPool(str(tmp_path / "no-such-dir" / "<model>.xml"))  # a path with a '<'
    with pytest.raises(ValueError, match="gripper"):
        subdiff.RolloutPool("<mujoco><worldbody/></mujoco>")


def test_a_diverged_rollout_is_nan_from_its_step_on(rope_xml):
    model, data = moving_rope(rope_xml, steps=0)
    pool = subdiff.RolloutPool(rope_xml, threads=1, substeps=SUBSTEPS)
    controls = np.zeros((2, 4, 3))
    controls[1, 2] = np.nan
    keypoints = pool.rollout(get_state(model, data), controls)
    assert np.isfinite(keypoints[0]).all() and np.isfinite(keypoints[1, :2]).all()
    assert np.isnan(keypoints[1, 2:]).all()
