"""MuJoCo's own threaded rollout (mujoco.rollout) on the batches of benches/rollout.rs.

Per model (the list of benches/src/lib.rs's MODELS): same XML, same start (the model's initial
state), same batch: 80 rollouts x 10 control steps x S substeps, the gripper's mocap target
moving linearly across each control step (given here per physics step, control_spec =
mjSTATE_MOCAP_POS; other mocap bodies stay where the model puts them). Prints steps/s at 1 and
2 threads, then the table against the criterion estimates of the same run.

Like for like: mujoco.rollout records the full physics state after every physics step, the
pool the keypoints after each control step. The criterion run times the raw mj_step loop with
and without that recording (raw_mj_step_full_state/1 against raw_mj_step/1); the table adds
its cost to the pool's time (divided over the threads) for the like-for-like ratio.
"""

import argparse
import os
import platform
import time

import mujoco
import numpy as np
from mujoco import rollout

import timing
from timing import median_seconds

SAMPLES, HORIZON = 80, 10
# (name, file under assets/, substeps): benches/src/lib.rs's MODELS.
MODELS = [("chain", "models/chain.xml", 10), ("rope", "models/rope.xml", 5),
          ("notebook", "models/notebook.xml", 5)]


def fan_mocap(mocap, substeps):
    """Per-physics-step mocap targets [N, H*S, nmocap*3] for benches/src/lib.rs's fan_controls:
    body 0 (the gripper) moves, the others stay at `mocap`'s rows."""
    angles = 2 * np.pi * np.arange(SAMPLES) / SAMPLES
    u = np.stack([0.01 * np.cos(angles), 0.01 * np.sin(angles), np.full(SAMPLES, 0.002)], axis=1)
    progress = np.arange(1, HORIZON * substeps + 1) / substeps  # control steps done after each substep
    targets = np.tile(mocap.reshape(1, 1, -1), (SAMPLES, HORIZON * substeps, 1))
    targets[:, :, :3] = mocap[0][None, None, :] + progress[None, :, None] * u[:, None, :]
    return targets


def time_rollout(model, substeps, threads, repeats):
    datas = [mujoco.MjData(model) for _ in range(threads)]
    data = datas[0]
    mujoco.mj_resetData(model, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, initial, spec)
    initial = np.tile(initial, (SAMPLES, 1))
    control = fan_mocap(data.mocap_pos.copy(), substeps)
    nstep = HORIZON * substeps
    state = np.empty((SAMPLES, nstep, initial.shape[1]))
    sensordata = np.empty((SAMPLES, nstep, model.nsensordata))
    kwargs = dict(control_spec=mujoco.mjtState.mjSTATE_MOCAP_POS, state=state, sensordata=sensordata,
                  persistent_pool=threads > 1)
    run = lambda: rollout.rollout(model, datas if threads > 1 else data, initial, control, **kwargs)
    seconds = median_seconds(run, repeats, warmup=3)
    rollout.shutdown_persistent_pool()
    return SAMPLES * nstep / seconds


def model_table(root, criterion, name, file, substeps, repeats):
    model = mujoco.MjModel.from_xml_path(os.path.join(root, "assets", file))
    steps = SAMPLES * HORIZON * substeps
    peer = {t: time_rollout(model, substeps, t, repeats) for t in (1, 2)}
    seconds = lambda bench: criterion.seconds(f"{name}_rollout/{bench}")
    raw, full = seconds("raw_mj_step/1"), seconds("raw_mj_step_full_state/1")
    pool = {t: seconds(f"rollout_pool/{t}") for t in (1, 2)}

    print(f"\n{name} ({file}, {model.opt.timestep * 1e3:g} ms x {substeps}): "
          f"{SAMPLES} x {HORIZON} x {substeps} physics steps")
    print("| measurement | threads | steps/s | ratio | target |")
    print("|---|---|---|---|---|")
    rate = lambda s: None if s is None else steps / s
    fmt = lambda r: "missing" if r is None else f"{r:,.0f}"
    print(f"| (a) raw mj_step loop (criterion) | 1 | {fmt(rate(raw))} | | |")
    record = None
    if raw is not None and full is not None:
        record = max(0.0, full - raw)  # within noise it can come out negative: count it as free
        print(f"| (a') (a) recording the full state every step | 1 | {fmt(rate(full))} | "
              f"{raw / full:.3f} of (a) | |")
    for t in (1, 2):
        print(f"| (c) mujoco.rollout (Python, C++ threads) | {t} | {fmt(peer[t])} | | |")
    for t in (1, 2):
        if pool[t] is None or raw is None:
            print(f"| (b) RolloutPool | {t} | {fmt(rate(pool[t]))} | run `cargo xtask bench` first | |")
            continue
        b = rate(pool[t])
        print(f"| (b) RolloutPool vs (a) x threads | {t} | {fmt(b)} | {b / (rate(raw) * t):.3f} | >= 0.9 |")
        print(f"| (b) RolloutPool vs (c), native outputs | {t} | {fmt(b)} | {b / peer[t]:.3f} | |")
        if record is not None:
            like = rate(pool[t] + record / t)
            print(f"| (b) + the full-state record vs (c), like for like | {t} | {fmt(like)} | "
                  f"{like / peer[t]:.3f} | >= 1.0 |")


def mppi_table(criterion):
    overhead = criterion.seconds("mppi_iteration/overhead")
    if overhead is None:
        return
    print("\nMPPI iteration (K = 80, H = 10, du = 3): overhead against the rollouts of the same batch")
    print("| measurement | threads | time | overhead / rollout | target |")
    print("|---|---|---|---|---|")
    print(f"| MPPI overhead (noise, goal-set cost over 17 subgoals + SDF, weights, update) | 1 | {overhead * 1e3:.3f} ms | | |")
    for t in (1, 2):
        rollout_s = criterion.seconds(f"chain_rollout/rollout_pool/{t}")
        full = criterion.seconds(f"mppi_iteration/rollout_pool/{t}")
        if rollout_s is not None:
            print(f"| RolloutPool batch | {t} | {rollout_s * 1e3:.1f} ms | {overhead / rollout_s:.4f} | <= 0.05 |")
        if full is not None:
            print(f"| full MPPI iteration with the pool | {t} | {full * 1e3:.1f} ms | | |")


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--root", required=True, help="the repository")
    timing.add_arguments(parser)
    parser.add_argument("--repeats", type=int, default=60)
    args = parser.parse_args()

    print(f"\nRollout benchmark, {platform.machine()}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d')}")
    criterion = timing.Criterion(args.criterion, args.since)
    for name, file, substeps in MODELS:
        model_table(args.root, criterion, name, file, substeps, args.repeats)
    mppi_table(criterion)
    criterion.report()


if __name__ == "__main__":
    main()
