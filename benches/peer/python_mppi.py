"""One MPPI command on the rope from Python: subdiff.Mppi + subdiff.RolloutPool against
pytorch_mppi whose dynamics call mujoco.rollout once per iteration, side by side.

Both: K = 80 samples, H = 10 steps, 2 iterations a command, Σ = 0.001·I, λ = 0.02, controls
bounded to ±2 cm per axis and scaled to at most 2 cm long by the simulator's rule, the rope's
20 ms control step (5 physics steps, the gripper's mocap target moved linearly across them),
the same cost: the sum over the horizon of the stacked distance of the keypoints to a goal.
- ours: `Mppi.command_rollouts(state, cost)`, the cost calling `RolloutPool.rollout` (the
  mjSTATE_INTEGRATION state; keypoints [K, H, 10, 3]);
- pytorch_mppi (`step_dependent_dynamics=True`): at t = 0 its dynamics rolls out all K
  sequences (`mppi.perturbed_action`) with `mujoco.rollout` from the full physics state over
  K copies, the keypoints read by framepos sensors added to the same MJCF through MjSpec (one
  extra physics step holds the last control, so that the sensors see the final state); the
  other steps return the cached keypoints.
Same threads on both sides. Prints commands per second and physics steps per second.
Run by `bash benches/peer/run.sh python_mppi` (its venv holds torch, pytorch_mppi and subdiff).
"""

import argparse
import os
import platform

import mujoco
import numpy as np
import torch
from mujoco import rollout
from pytorch_mppi import MPPI

import subdiff
from timing import median_seconds

K, H, SUBSTEPS, MAX_DELTA = 80, 10, 5, 0.02
SIGMA, LAMBDA = 0.001, 0.02


def clamp_norm(u):
    """Controls [..., 3] scaled down to at most MAX_DELTA long (the simulator's rule)."""
    norm = np.linalg.norm(u, axis=-1, keepdims=True)
    return u * np.minimum(1.0, MAX_DELTA / np.maximum(norm, 1e-300))


class PytorchPeer:
    """pytorch_mppi over mujoco.rollout, one rollout call per iteration."""

    def __init__(self, xml, threads, start_data, goal):
        spec = mujoco.MjSpec.from_file(xml)
        for i in range(10):
            spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"k{i}")
        self.model = spec.compile()
        self.datas = [mujoco.MjData(self.model) for _ in range(threads)]
        self.threads = threads
        self.goal = torch.tensor(goal.reshape(-1), dtype=torch.float64)
        self.mocap0 = None
        self.cache = None
        self.mppi = MPPI(self.dynamics, self.running_cost, nx=30,
                         noise_sigma=SIGMA * torch.eye(3, dtype=torch.float64), num_samples=K,
                         horizon=H, lambda_=LAMBDA, u_min=torch.full((3,), -MAX_DELTA, dtype=torch.float64),
                         u_max=torch.full((3,), MAX_DELTA, dtype=torch.float64), step_dependent_dynamics=True)
        self.full = None

    def set_start(self, data):
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        full = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, data, full, spec)
        self.full = np.tile(full, (K, 1))
        self.mocap0 = data.mocap_pos[0].copy()

    def dynamics(self, state, u, t):
        if t == 0:
            actions = clamp_norm(self.mppi.perturbed_action.numpy())      # [K, H, 3]
            ends = self.mocap0 + np.cumsum(actions, axis=1)               # after each step
            starts = np.concatenate([np.broadcast_to(self.mocap0, (K, 1, 3)), ends[:, :-1]], axis=1)
            fractions = np.arange(1, SUBSTEPS + 1) / SUBSTEPS
            targets = starts[:, :, None] + fractions[None, None, :, None] * actions[:, :, None]
            targets = targets.reshape(K, H * SUBSTEPS, 3)
            targets = np.concatenate([targets, targets[:, -1:]], axis=1)   # hold: sensors see the end
            _, sensors = rollout.rollout(self.model, self.datas if self.threads > 1 else self.datas[0],
                                         self.full, targets, control_spec=mujoco.mjtState.mjSTATE_MOCAP_POS,
                                         persistent_pool=self.threads > 1)
            self.cache = torch.from_numpy(sensors[:, SUBSTEPS::SUBSTEPS][:, :H].copy())  # [K, H, 30]
        return self.cache[:, t]

    def running_cost(self, state, u, t):
        return torch.linalg.norm(state - self.goal, dim=1)

    def command(self, state):
        self.mppi.command(state, shift_nominal_trajectory=False)
        return self.mppi.command(state)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", required=True)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--criterion", help="unused (the run.sh convention)")
    parser.add_argument("--since", help="unused (the run.sh convention)")
    args = parser.parse_args()
    xml = os.path.join(args.root, "assets", "models", "rope.xml")
    model = mujoco.MjModel.from_xml_path(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    sites = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"k{i}") for i in range(10)]
    goal = data.site_xpos[sites] + [0.0, 0.1, 0.0]
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    steps = 2 * K * H * SUBSTEPS
    print(f"One MPPI command on the rope (K = {K}, H = {H}, 2 iterations, {SUBSTEPS} physics steps "
          f"a control step), median of {args.repeats}; {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores")
    print("| threads | pytorch_mppi + mujoco.rollout | subdiff.Mppi + RolloutPool | speed-up |")
    print("|---|---|---|---|")
    for threads in (1, 2):
        torch.set_num_threads(threads)
        pool = subdiff.RolloutPool(xml, threads=threads, substeps=SUBSTEPS)
        ours = subdiff.Mppi(num_samples=K, horizon=H, noise_sigma=[SIGMA] * 3, temperature=LAMBDA,
                            first_iterations=2, iterations=2)
        flat_goal = goal.reshape(1, 1, -1)
        cost = lambda s, controls: np.linalg.norm(pool.rollout(s, controls).reshape(K, H, -1) - flat_goal,
                                                  axis=2).sum(axis=1)
        ours_s = median_seconds(lambda: ours.command_rollouts(state, cost), args.repeats, warmup=3)
        peer = PytorchPeer(xml, threads, data, goal)
        peer.set_start(data)
        peer_s = median_seconds(lambda: peer.command(torch.from_numpy(state)), args.repeats, warmup=3)
        rollout.shutdown_persistent_pool()
        print(f"| {threads} | {peer_s * 1e3:.2f} ms ({steps / peer_s / 1e3:.0f} k steps/s) | "
              f"{ours_s * 1e3:.2f} ms ({steps / ours_s / 1e3:.0f} k steps/s) | **{peer_s / ours_s:.2f}×** |")


if __name__ == "__main__":
    main()
