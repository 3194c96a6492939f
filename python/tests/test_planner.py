"""subdiff.Task.fit_state and subdiff.Planner: keypoints in, a fitted state, commands out."""

import os
from pathlib import Path

import numpy as np
import pytest

import subdiff


@pytest.mark.parametrize("task_name", ["rope", "notebook"])
def test_a_goals_keypoints_fit_a_state_whose_keypoints_are_within_a_millimetre(task_name):
    task = subdiff.Task(task_name)
    pair = task.pair(task.pairs()[0])
    sim = task.simulator()
    sim.set_state(pair["start"])
    sim.play([[sim.gripper[0] + 0.1, sim.gripper[1] - 0.1, sim.gripper[2] + 0.05]], settle=10)
    state, rms = task.fit_state(sim.keypoints, sim.gripper)
    fitted = task.simulator()
    fitted.set_state(state)
    assert np.linalg.norm(fitted.keypoints - sim.keypoints, axis=1).max() < 1e-3
    assert rms < 1e-3
    np.testing.assert_array_equal(fitted.gripper, sim.gripper)


def test_mppi_fed_keypoints_closes_on_its_goal():
    task = subdiff.Task("rope")
    sim = task.simulator()
    goal = sim.keypoints + [0.0, 0.05, 0.0]
    planner = subdiff.Planner.load("rope", "mppi", threads=1)
    planner.reset(goal)
    before = np.linalg.norm(sim.keypoints - goal)
    for _ in range(15):
        step = planner.plan(sim.keypoints, sim.gripper)
        assert step["chain"].shape == (1, 10, 3) and step["fit_rms"] < 1e-3
        sim.step(step["command"])
    assert np.linalg.norm(sim.keypoints - goal) < 0.7 * before


def test_the_subgoal_diffuser_generates_a_chain_ending_at_the_goal():
    task = subdiff.Task("rope")
    pair = task.pair("circle")
    sim = task.simulator()
    sim.set_state(pair["start"])
    planner = subdiff.Planner.load("rope", "subgoal-diffuser", threads=1)
    assert planner.name == "subgoal-diffuser"
    planner.reset(pair["goal"])
    step = planner.plan(sim.keypoints, sim.gripper)
    assert step["generated"] and step["chain"].shape[0] > 1
    np.testing.assert_allclose(step["chain"][-1], pair["goal"])
    assert np.isfinite(step["command"]).all() and np.abs(step["command"]).max() <= 0.02
    second = planner.plan(sim.keypoints, sim.gripper)
    assert not second["generated"] and second["chain"].shape[0] <= step["chain"].shape[0]


def test_planner_misuse_is_one_clear_error():
    with pytest.raises(ValueError, match="unknown method `ours`"):
        subdiff.Planner.load("rope", "ours")
    planner = subdiff.Planner.load("rope", "mppi", threads=1)
    with pytest.raises(RuntimeError, match="reset"):
        planner.plan(np.zeros((10, 3)), np.zeros(3))
    with pytest.raises(ValueError, match=r"keypoints \[10, 3\]"):
        planner.reset(np.zeros((9, 3)))


def test_models_of_another_task_are_refused_and_table_rows_load_by_name():
    rope_models = Path(__file__).resolve().parents[2] / "assets" / "checkpoints" / "rope"
    with pytest.raises(ValueError, match="made for the `rope` task, not `notebook`"):
        subdiff.Planner.load("notebook", "subgoal-diffuser", models=rope_models, threads=1)
    # An ablation is a row like any other: its own config file over the chosen one.
    ablation = subdiff.Planner.load("rope", "no-redistribution", threads=1)
    assert ablation.name == "subgoal-diffuser"


def test_the_networks_run_on_x86_64_v3_on_every_x86_64_cpu_with_fma():
    # A default build leaves gemm's AVX-512 kernels out: AVX-512 CPUs run x86-64-v3 too.
    flags = set()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                break
    level = subdiff.kernels()
    assert level in {"x86-64-v3", "x86-64-v4", "neon", "scalar"}
    opted_in = os.environ.get("SUBDIFF_KERNELS") == "x86-64-v4" and "avx512f" in flags
    if {"avx2", "fma"} <= flags:
        assert level == ("x86-64-v4" if opted_in else "x86-64-v3")
