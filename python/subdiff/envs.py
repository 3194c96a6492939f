"""The rope and the notebook as Gymnasium environments, in Gymnasium-Robotics' goal-conditioned
convention: ``gymnasium.make("subdiff/Rope-v0")`` and ``gymnasium.make("subdiff/Notebook-v0")``.

- Observation: a dict of ``observation`` (the K keypoints then the gripper, ``[3K + 3]``
  metres), ``achieved_goal`` (the keypoints, ``[3K]``) and ``desired_goal`` (the goal's).
- Action: the gripper's displacement over one control step (20 ms), metres, in
  ``Box(-max_delta, max_delta, (3,))``; the simulator scales a longer one down to
  ``max_delta`` (2 cm), keeping its direction.
- Reward: minus the paper's distance, the norm of the stacked keypoint difference, in metres
  (``compute_reward`` is vectorised over leading dimensions, as HER needs).
- ``terminated`` when that distance is below ``success_threshold`` (default 0.02 m, 2 cm);
  ``truncated`` at the task's episode limit (200 steps for the rope, 350 for the notebook).
- ``reset(seed=s)`` draws the goal by this rule, from the environment's generator: the start
  is the task's seeded start (a draw of 2^32); then 1 to 3 gripper waypoints uniform in the
  task's workspace box, each one the task would send its random policy to (the rope's within
  reach of its anchor), played straight at full speed and followed by 25 still steps; the goal
  is the keypoints then. A draw whose motion would take more than the episode limit is drawn
  again. The episode then starts from the start state.
- ``reset(options={"pair": name})`` loads a test pair instead (``"set"``: ``authored``, the
  default, ``validation``, ``50`` or ``obstacles``).
- ``render_mode="rgb_array"`` renders the scene offscreen through MuJoCo's own renderer, the
  goal's keypoints drawn as green spheres, on the OpenGL context ``MUJOCO_GL`` names
  (``egl``, ``osmesa`` or ``glfw``); unset, GLFW with a display and OSMesa without one
  (Debian: ``apt install libosmesa6``), whatever ``mujoco`` chose when first imported.
"""

import importlib
import os

import mujoco
import numpy as np
import gymnasium as gym
from gymnasium import spaces

from . import _native

SETTLE_STEPS = 25
"""Still steps after a drawn goal's waypoints, so that the object comes to rest."""

POSITION_BOUND = 10.0
"""The observation boxes' bound, metres: far beyond any reachable position."""


class SubdiffEnv(gym.Env):
    """A task of the paper as a goal-conditioned Gymnasium environment (the module's doc)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, task, render_mode=None, success_threshold=0.02, width=480, height=480):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.task = _native.Task(task)
        self.render_mode = render_mode
        self.success_threshold = float(success_threshold)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.task.control_period)}
        size = 3 * self.task.num_keypoints
        box = lambda n: spaces.Box(-POSITION_BOUND, POSITION_BOUND, (n,), np.float64)
        self.observation_space = spaces.Dict(
            {"observation": box(size + 3), "achieved_goal": box(size), "desired_goal": box(size)}
        )
        bound = self.task.max_delta
        self.action_space = spaces.Box(-bound, bound, (3,), np.float64)
        self._sim = self.task.simulator()
        self._goal = self._sim.keypoints.reshape(-1)
        self._steps = 0
        self._size = (width, height)
        self._renderer = None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = options or {}
        if "pair" in options:
            pair = self.task.pair(options["pair"], options.get("set", "authored"))
            start, goal = pair["start"], pair["goal"]
        else:
            start, goal = self._draw_goal()
        self._sim.set_state(start)
        self._goal = np.asarray(goal, dtype=np.float64).reshape(-1).copy()
        self._steps = 0
        observation = self._observation()
        return observation, self._info(observation)

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (3,) or not np.isfinite(action).all():
            raise ValueError(f"an action is 3 finite gripper displacements (metres), got {action!r}")
        self._sim.step(action)
        self._steps += 1
        observation = self._observation()
        info = self._info(observation)
        reward = float(self.compute_reward(observation["achieved_goal"], observation["desired_goal"], info))
        terminated = bool(info["is_success"])
        truncated = self._steps >= self.task.episode_limit
        return observation, reward, terminated, truncated, info

    def compute_reward(self, achieved_goal, desired_goal, info):
        """Minus the stacked keypoint distance, metres, over the last axis."""
        return -np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = _Renderer(self.task, *self._size)
        return self._renderer.render(self._sim.state, self._goal.reshape(-1, 3))

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _draw_goal(self):
        rng = self.np_random
        start = self.task.start_state(int(rng.integers(2**32)))
        low, high = (np.asarray(corner) for corner in self.task.workspace)
        while True:
            count = int(rng.integers(1, 4))
            waypoints = []
            while len(waypoints) < count:
                point = rng.uniform(low, high)
                if self.task.accepts_target(point.tolist()):
                    waypoints.append(point.tolist())
            self._sim.set_state(start)
            if self._sim.play(waypoints, settle=SETTLE_STEPS) <= self.task.episode_limit:
                return start, self._sim.keypoints

    def _observation(self):
        keypoints = self._sim.keypoints.reshape(-1)
        return {
            "observation": np.concatenate([keypoints, self._sim.gripper]),
            "achieved_goal": keypoints,
            "desired_goal": self._goal.copy(),
        }

    def _info(self, observation):
        distance = float(np.linalg.norm(observation["achieved_goal"] - observation["desired_goal"]))
        return {"distance_cm": 100.0 * distance, "is_success": distance < self.success_threshold}


class _Renderer:
    """MuJoCo's offscreen rendering of the task's model, from the simulator's state vector."""

    def __init__(self, task, width, height):
        self._model = mujoco.MjModel.from_xml_path(task.model_path)
        self._data = mujoco.MjData(self._model)
        self._context = _gl_context(width, height)
        self._context.make_current()
        self._mjr = mujoco.MjrContext(self._model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        self._viewport = mujoco.MjrRect(0, 0, width, height)
        self._scene = mujoco.MjvScene(self._model, maxgeom=2000)
        self._option, self._perturb = mujoco.MjvOption(), mujoco.MjvPerturb()
        low, high = (np.asarray(corner) for corner in task.workspace)
        self._camera = mujoco.MjvCamera()
        self._camera.lookat[:] = [(low[0] + high[0]) / 2, (low[1] + high[1]) / 2, 0.0]
        self._camera.distance = 1.6 * float(np.max(high[:2] - low[:2]))
        self._camera.azimuth, self._camera.elevation = 90.0, -60.0

    def render(self, state, goal):
        mujoco.mj_setState(self._model, self._data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(self._model, self._data)
        scene = self._scene
        mujoco.mjv_updateScene(self._model, self._data, self._option, self._perturb, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL, scene)
        for point in goal[: scene.maxgeom - scene.ngeom]:
            mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE,
                                np.array([0.015, 0.0, 0.0]), point, np.eye(3).reshape(-1),
                                np.array([0.1, 0.8, 0.2, 0.7], dtype=np.float32))
            scene.ngeom += 1
        self._context.make_current()
        mujoco.mjr_render(self._viewport, scene, self._mjr)
        pixels = np.empty((self._viewport.height, self._viewport.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(pixels, None, self._viewport, self._mjr)
        return np.flipud(pixels).copy()

    def close(self):
        self._mjr.free()
        self._context.free()
        # Dropped now, while the GL modules are alive: mujoco's GLContext frees again on
        # deletion, which fails once the interpreter is shutting down.
        self._context = None


# What each backend needs from the system, for the one error a missing library gives.
_GL_NEEDS = {
    "osmesa": "libOSMesa (Debian: apt install libosmesa6)",
    "egl": "libEGL and a GPU driver (Debian: apt install libegl1)",
    "glfw": "a display and libglfw (Debian: apt install libglfw3)",
}


def _gl_context(width, height):
    """An offscreen GL context of the backend MUJOCO_GL names, or of the machine's default."""
    backend = os.environ.get("MUJOCO_GL", "").lower() or ("glfw" if os.environ.get("DISPLAY") else "osmesa")
    if backend not in _GL_NEEDS:
        raise ValueError(f"MUJOCO_GL={backend!r}: rendering needs egl, osmesa or glfw")
    try:
        # A missing library shows at the import (OSError) or only at the first GL call, as
        # PyOpenGL's NullFunctionError from inside the context: either way, the same message.
        return importlib.import_module(f"mujoco.{backend}").GLContext(width, height)
    except Exception as err:
        raise RuntimeError(f"cannot render with MUJOCO_GL={backend}: it needs {_GL_NEEDS[backend]} "
                           f"({type(err).__name__}: {err})") from err


class RopeEnv(SubdiffEnv):
    """``subdiff/Rope-v0``: the rope task."""

    def __init__(self, **kwargs):
        super().__init__("rope", **kwargs)


class NotebookEnv(SubdiffEnv):
    """``subdiff/Notebook-v0``: the notebook task."""

    def __init__(self, **kwargs):
        super().__init__("notebook", **kwargs)


def register():
    """Registers the environments with Gymnasium (``import subdiff`` does)."""
    for name, cls, limit in (("Rope-v0", "RopeEnv", 200), ("Notebook-v0", "NotebookEnv", 350)):
        env_id = f"subdiff/{name}"
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=f"subdiff.envs:{cls}", max_episode_steps=limit)
