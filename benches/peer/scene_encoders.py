"""The PyTorch twin of the scene encoders of crates/diffusion/benches/scene_step.rs
(`scene_encoders/<cnn|pointnet>/<threads>`), timed side by side with them.

The same shapes as `subdiff_diffusion::{SceneCnn, PointNet}` at their defaults, forward and
backward of a batch of 32 with the loss mean(feature²), no optimiser:
- the global encoder: four stride-2 3-D convolutions (kernel 3, padding 1; 8, 16, 32, 32
  channels), each followed by GroupNorm (4 groups) and Mish, over a [32, 1, 32, 25, 19] volume
  (the notebook's workspace grid), the mean over the remaining voxels, a linear map to 32;
- the local encoder: PointNet++ over 32 clouds of 50 points with one feature each (the two
  covers' 5 × 5 grids): set abstraction to 32 centres (radius 0.08, 16 neighbours, MLP 16, 32),
  then to 8 (radius 0.2, 8 neighbours, MLP 32, 64), then the global level (MLP 64, 32) and the
  max over the centres. Farthest point sampling and the ball query run inside the timed
  forward, as they do in ours (on the CPU, without a gradient).

Each encoder runs eager and under `torch.compile` (inductor, CPU), its compile time (the first
calls) on its own line; a way that fails here is printed as failed with its error. Prints, at
1 and 2 threads, each way's median, ours from the criterion results of the same run, and ours
against the faster way (target ≤ 1.0).
"""

import argparse
import os
import platform
import time

import torch
import torch.nn.functional as F
from torch import nn

import timing
from timing import median_seconds

BATCH, VOLUME, POINTS = 32, (32, 25, 19), 50


class SceneCnn(nn.Module):
    def __init__(self, channels=(8, 16, 32, 32), groups=4, feature=32):
        super().__init__()
        layers, inputs = [], 1
        for outputs in channels:
            layers += [nn.Conv3d(inputs, outputs, 3, stride=2, padding=1),
                       nn.GroupNorm(groups, outputs), nn.Mish()]
            inputs = outputs
        self.levels = nn.Sequential(*layers)
        self.head = nn.Linear(inputs, feature)

    def forward(self, volumes):
        return self.head(self.levels(volumes).flatten(2).mean(2))


def mlp(inputs, widths):
    layers = []
    for width in widths:
        layers += [nn.Linear(inputs, width), nn.Mish()]
        inputs = width
    return nn.Sequential(*layers)


def farthest_point_sampling(xyz, m):
    """Indices [B, m] of m points spread out by farthest point sampling from point 0."""
    batch, n, _ = xyz.shape
    chosen = torch.zeros(batch, m, dtype=torch.long)
    nearest = torch.full((batch, n), float("inf"))
    last = torch.zeros(batch, dtype=torch.long)
    rows = torch.arange(batch)
    for i in range(1, m):
        d = ((xyz - xyz[rows, last][:, None]) ** 2).sum(-1)
        nearest = torch.minimum(nearest, d)
        last = nearest.argmax(1)
        chosen[:, i] = last
    return chosen


def ball_query(xyz, centres, radius, k):
    """Indices [B, M, k] of the first k points within `radius` of each centre in index order,
    short groups filled with their first member."""
    n = xyz.shape[1]
    d = ((centres[:, :, None] - xyz[:, None]) ** 2).sum(-1)
    order = torch.where(d <= radius ** 2, torch.arange(n), n).sort(-1).values[..., :k]
    return torch.where(order == n, order[..., :1], order)


class PointNet(nn.Module):
    LEVELS = ((32, 0.08, 16, (16, 32)), (8, 0.2, 8, (32, 64)))

    def __init__(self, features=1, global_widths=(64, 32)):
        super().__init__()
        self.mlps, channels = nn.ModuleList(), features
        for _, _, _, widths in self.LEVELS:
            self.mlps.append(mlp(3 + channels, widths))
            channels = widths[-1]
        self.globe = mlp(3 + channels, global_widths)

    def forward(self, xyz, feats):
        rows = torch.arange(xyz.shape[0])[:, None]
        for (m, radius, k, _), shared in zip(self.LEVELS, self.mlps):
            with torch.no_grad():
                centres = xyz[rows, farthest_point_sampling(xyz, m)]
                groups = ball_query(xyz, centres, radius, k)
            grouped = torch.cat([xyz[rows[:, :, None], groups] - centres[:, :, None],
                                 feats[rows[:, :, None], groups]], -1)
            feats, xyz = shared(grouped).max(2).values, centres
        return self.globe(torch.cat([xyz, feats], -1)).max(1).values


def way(net, inputs, compiled):
    """One timed call, forward and backward, of `net` (compiled or not) on `inputs`."""
    run = torch.compile(net) if compiled else net

    def call():
        net.zero_grad(set_to_none=True)
        run(*inputs).pow(2).mean().backward()

    return call


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    timing.add_arguments(parser)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    criterion = timing.Criterion(args.criterion, args.since)

    torch.manual_seed(0)
    volumes = torch.rand(BATCH, 1, *VOLUME) * 2 - 1
    xyz = torch.rand(BATCH, POINTS, 3) * torch.tensor([0.3, 0.2, 0.05])
    feats = torch.rand(BATCH, POINTS, 1) * 2 - 1
    encoders = {"cnn": (SceneCnn(), (volumes,)), "pointnet": (PointNet(), (xyz, feats))}
    for threads in (1, 2):
        torch.set_num_threads(threads)
        print(f"\nScene encoders, forward + backward of a batch of {BATCH}, {platform.machine()}, "
              f"{os.cpu_count()} cores, torch {torch.__version__} ({threads} threads, kernels "
              f"{torch.backends.cpu.get_cpu_capability()}), {time.strftime('%Y-%m-%d')}")
        print("| encoder | PyTorch eager | PyTorch compiled | ours (candle) | ours / faster |")
        print("|---|---|---|---|---|")
        notes = []
        for name, (net, inputs) in encoders.items():
            timings = {}
            for compiled in (False, True):
                label = "compiled" if compiled else "eager"
                torch._dynamo.reset()
                try:
                    call = way(net, inputs, compiled)
                    began = time.perf_counter()
                    call()
                    if compiled:
                        notes.append(f"torch.compile's first call of {name} at {threads} thread(s), "
                                     f"outside the figures: {time.perf_counter() - began:.1f} s")
                    timings[label] = median_seconds(call, args.repeats, warmup=3)
                except Exception as error:  # reported, not dropped
                    timings[label] = error
                    notes.append(f"{name}, {label}, failed at {threads} thread(s): "
                                 f"{type(error).__name__}: {str(error).strip()[:300]}")
            ours = criterion.seconds(f"scene_encoders/{name}/{threads}")
            timed = [t for t in timings.values() if isinstance(t, float)]
            cell = lambda t: f"{t * 1e3:.2f} ms" if isinstance(t, float) else "failed"
            mine = "missing or stale: run `cargo xtask bench`" if ours is None else cell(ours)
            ratio = f"**{ours / min(timed):.2f}**" if ours is not None and timed else ""
            print(f"| {name} | {cell(timings['eager'])} | {cell(timings['compiled'])} | {mine} | {ratio} |")
        for note in notes:
            print(note)
    criterion.report()


if __name__ == "__main__":
    main()
