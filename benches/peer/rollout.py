"""MuJoCo's own threaded rollout (mujoco.rollout) on the batch of benches/rollout.rs.

Same XML, same start (the model's initial state), same batch: 80 rollouts x 10 control steps x
10 substeps, the mocap target moving linearly across each control step (given here per physics
step, control_spec = mjSTATE_MOCAP_POS). Prints steps/s at 1 and 2 threads, then the table
against the criterion estimates of the same run.
"""

import argparse
import os
import platform
import time

import mujoco
import numpy as np
from mujoco import rollout

from timing import criterion_seconds, median_seconds

SAMPLES, HORIZON, SUBSTEPS = 80, 10, 10


def fan_mocap(start):
    """Per-physics-step mocap targets [N, H*S, 3] for benches/src/lib.rs's fan_controls."""
    angles = 2 * np.pi * np.arange(SAMPLES) / SAMPLES
    u = np.stack([0.01 * np.cos(angles), 0.01 * np.sin(angles), np.full(SAMPLES, 0.002)], axis=1)
    progress = np.arange(1, HORIZON * SUBSTEPS + 1) / SUBSTEPS  # control steps done after each substep
    return start[None, None, :] + progress[None, :, None] * u[:, None, :]


def time_rollout(model, threads, repeats):
    datas = [mujoco.MjData(model) for _ in range(threads)]
    data = datas[0]
    mujoco.mj_resetData(model, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, initial, spec)
    initial = np.tile(initial, (SAMPLES, 1))
    control = fan_mocap(data.mocap_pos[0].copy())
    nstep = HORIZON * SUBSTEPS
    state = np.empty((SAMPLES, nstep, initial.shape[1]))
    sensordata = np.empty((SAMPLES, nstep, model.nsensordata))
    kwargs = dict(control_spec=mujoco.mjtState.mjSTATE_MOCAP_POS, state=state, sensordata=sensordata,
                  persistent_pool=threads > 1)
    run = lambda: rollout.rollout(model, datas if threads > 1 else data, initial, control, **kwargs)
    seconds = median_seconds(run, repeats, warmup=3)
    rollout.shutdown_persistent_pool()
    return SAMPLES * nstep / seconds


def criterion_rate(directory, bench):
    seconds = criterion_seconds(directory, "chain_rollout/" + bench)
    return None if seconds is None else SAMPLES * HORIZON * SUBSTEPS / seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", required=True)
    parser.add_argument("--criterion", required=True, help="criterion's output folder")
    parser.add_argument("--repeats", type=int, default=60)
    args = parser.parse_args()

    model = mujoco.MjModel.from_xml_path(args.model)
    peer = {threads: time_rollout(model, threads, args.repeats) for threads in (1, 2)}
    raw = criterion_rate(args.criterion, "raw_mj_step/1")
    pool = {t: criterion_rate(args.criterion, f"rollout_pool/{t}") for t in (1, 2)}

    print(f"\nRollout benchmark, {SAMPLES} x {HORIZON} x {SUBSTEPS} physics steps, "
          f"{platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    print("| measurement | threads | steps/s | ratio | target |")
    print("|---|---|---|---|---|")
    fmt = lambda rate: "missing" if rate is None else f"{rate:,.0f}"
    print(f"| (a) raw mj_step loop (criterion) | 1 | {fmt(raw)} | | |")
    for t in (1, 2):
        print(f"| (c) mujoco.rollout (Python, C++ threads) | {t} | {fmt(peer[t])} | | |")
    for t in (1, 2):
        if pool[t] is None or raw is None:
            print(f"| (b) RolloutPool | {t} | {fmt(pool[t])} | run `cargo xtask bench` first | |")
            continue
        print(f"| (b) RolloutPool vs (a) x threads | {t} | {fmt(pool[t])} | {pool[t] / (raw * t):.3f} | >= 0.9 |")
        print(f"| (b) RolloutPool vs (c) | {t} | {fmt(pool[t])} | {pool[t] / peer[t]:.3f} | >= 1.0 |")

    overhead = criterion_seconds(args.criterion, "mppi_iteration/overhead")
    if overhead is not None:
        print("\nMPPI iteration (K = 80, H = 10, du = 3): overhead against the rollouts of the same batch")
        print("| measurement | threads | time | overhead / rollout | target |")
        print("|---|---|---|---|---|")
        print(f"| MPPI overhead (noise, goal-set cost over 17 subgoals + SDF, weights, update) | 1 | {overhead * 1e3:.3f} ms | | |")
        for t in (1, 2):
            rollout_s = criterion_seconds(args.criterion, f"chain_rollout/rollout_pool/{t}")
            full = criterion_seconds(args.criterion, f"mppi_iteration/rollout_pool/{t}")
            if rollout_s is not None:
                print(f"| RolloutPool batch | {t} | {rollout_s * 1e3:.1f} ms | {overhead / rollout_s:.4f} | <= 0.05 |")
            if full is not None:
                print(f"| full MPPI iteration with the pool | {t} | {full * 1e3:.1f} ms | | |")


if __name__ == "__main__":
    main()
