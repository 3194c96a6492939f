"""Subgoal Diffuser from Python: MPPI, a native MuJoCo rollout pool, the rope and notebook tasks.

- ``Mppi``: model predictive path integral control over Python callables, in pytorch_mppi's
  calling convention (``command(state, dynamics, running_cost)``), or over whole control
  sequences (``command_rollouts(state, rollout_cost)``);
- ``RolloutPool``: K gripper-displacement sequences simulated in parallel from one MuJoCo state
  vector (``mujoco.mj_getState`` with ``mjSTATE_INTEGRATION``), the GIL released meanwhile;
- ``Task`` and ``Simulator``: the rope and the notebook (model, episode limit, seeded starts,
  test pairs) and one simulation stepped by gripper displacements;
- ``Planner``: MPPI alone or the Subgoal Diffuser over the shipped models, fed observed
  keypoints (``plan(keypoints, gripper)``), each fitted to a full MuJoCo state;
- the Gymnasium environments ``subdiff/Rope-v0`` and ``subdiff/Notebook-v0``
  (``subdiff.envs``), registered on import.

``subdiff`` runs on the MuJoCo library of the ``mujoco`` package (3.17.0): importing it imports
``mujoco`` first, so both share one library in the process.
"""

import pathlib

import mujoco

MUJOCO_VERSION = "3.17.0"
"""The MuJoCo release subdiff is built and tested against."""


def _mujoco_library():
    """The library file of the ``mujoco`` package, which ``import mujoco`` has mapped."""
    library = pathlib.Path(mujoco.__file__).parent / f"libmujoco.so.{MUJOCO_VERSION}"
    if not library.is_file():
        raise ImportError(
            f"subdiff needs MuJoCo {MUJOCO_VERSION}, but the mujoco package at "
            f"{pathlib.Path(mujoco.__file__).parent} (version {mujoco.__version__}) has no "
            f"{library.name}: pip install mujoco=={MUJOCO_VERSION}"
        )
    return library


MUJOCO_LIBRARY = _mujoco_library()
"""The path of the MuJoCo library subdiff and mujoco share."""

from . import _native  # noqa: E402  (after mujoco has mapped its library)

if _native.mujoco_version() != MUJOCO_VERSION or mujoco.mj_versionString() != MUJOCO_VERSION:
    raise ImportError(
        f"subdiff needs MuJoCo {MUJOCO_VERSION}: its native module runs on "
        f"{_native.mujoco_version()}, the mujoco package on {mujoco.mj_versionString()} "
        f"({MUJOCO_LIBRARY})"
    )

from ._native import Mppi, Planner, RolloutPool, Simulator, Task, kernels, mujoco_version  # noqa: E402
from . import envs  # noqa: E402

envs.register()

__all__ = [
    "MUJOCO_LIBRARY",
    "MUJOCO_VERSION",
    "Mppi",
    "Planner",
    "RolloutPool",
    "Simulator",
    "Task",
    "envs",
    "kernels",
    "mujoco_version",
]
