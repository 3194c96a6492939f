"""Shared fixtures: the repository's MJCF models and a MuJoCo reference stepper."""

import math
import pathlib

import mujoco
import numpy as np
import pytest

ASSETS = pathlib.Path(__file__).resolve().parents[2] / "assets"
INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


@pytest.fixture(scope="session")
def rope_xml():
    return str(ASSETS / "models" / "rope.xml")


def get_state(model, data):
    """The mjSTATE_INTEGRATION state vector of `data`."""
    state = np.empty(mujoco.mj_stateSize(model, INTEGRATION))
    mujoco.mj_getState(model, data, state, INTEGRATION)
    return state


def keypoint_sites(model):
    """The site ids of k0, k1, ... (the object keypoints)."""
    sites = []
    while (site := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"k{len(sites)}")) >= 0:
        sites.append(site)
    return sites


def reference_step(model, data, u, substeps, max_delta=0.02):
    """One control step as the simulator defines it, through the mujoco package alone: u
    scaled down to max_delta long, the gripper's mocap target moved linearly across the
    substeps, then the kinematics refreshed for the readout."""
    u = np.asarray(u, dtype=float)
    norm = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])  # summed in the simulator's order
    if norm > max_delta:
        u = u * (max_delta / norm)
    mocap = model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "gripper")]
    start = data.mocap_pos[mocap].copy()
    for j in range(1, substeps + 1):
        data.mocap_pos[mocap] = start + (j / substeps) * u
        mujoco.mj_step(model, data)
    mujoco.mj_kinematics(model, data)
