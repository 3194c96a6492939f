"""The PyTorch twin of the anchor net of crates/diffusion/benches/train_step.rs, timed side by
side with it.

The same network as `subdiff_diffusion::TemporalUnet` with no conditioning but the time step:
dim 32, dim_mults (1, 2, 4), kernel 5, GroupNorm with 8 groups, Mish, 30 channels; residual
blocks Conv1d-GroupNorm-Mish with FiLM (scale and shift) from the time embedding; linear
resampling between levels (length L down to ceil(L/2), back up to exactly L). A step is the
same too: chains [32, 30, 16], MSE against a fixed target, AdamW (lr 1e-3, weight decay 0, as
`AdamWConfig::default()` on our side).

PyTorch runs in four ways, each the same network (the same initial weights), batch and data:
- eager with AdamW at its CPU default (a for-loop over the parameters), the first peer row;
- eager with `AdamW(foreach=True)`, and with `AdamW(fused=True)`;
- `torch.compile` (inductor, CPU) of the network, with the fastest of those three optimisers at
  that thread count (by its share of the step). Its compile time, the first calls of each of
  its graphs, is printed on its own line, outside the per-step figures.
A way that fails here (inductor without a C++ compiler, say) is printed as failed, with its
error, and the others go on.

Prints, at 1 and 2 threads (`torch.set_num_threads`), the median forward (with the loss),
forward + backward and whole-step times and the batch-1 forward (no gradient) of each way, the
table against the criterion estimates of the same `cargo xtask bench` run
(`unet_train/<part>/<threads>`), ours against the fastest PyTorch way; the step's achieved
rate against the machine's (the operation count and the GEMMs of the same criterion run,
`unet_train/flops.json` and `gemm/<threads>`), with PyTorch's own count of the twin's step
(`FlopCounterMode`) beside ours; and the heaviest ops of the fastest way's step at 2 threads
(torch.profiler).
"""

import argparse
import copy
import json
import math
import os
import platform
import time

import torch
import torch.nn.functional as F
from torch import nn

import timing
from timing import median_seconds

BATCH, CHANNELS, LENGTH = 32, 30, 16
DIM, DIM_MULTS, KERNEL, GROUPS = 32, (1, 2, 4), 5, 8


class ConvBlock(nn.Module):
    def __init__(self, inputs, outputs, kernel=KERNEL, groups=GROUPS):
        super().__init__()
        self.conv = nn.Conv1d(inputs, outputs, kernel, padding=kernel // 2)
        self.norm = nn.GroupNorm(groups, outputs)

    def forward(self, x):
        return F.mish(self.norm(self.conv(x)))


class ResidualBlock(nn.Module):
    def __init__(self, inputs, outputs, cond, kernel=KERNEL, groups=GROUPS):
        super().__init__()
        self.first = ConvBlock(inputs, outputs, kernel, groups)
        self.second = ConvBlock(outputs, outputs, kernel, groups)
        self.film = nn.Linear(cond, 2 * outputs)
        self.skip = nn.Conv1d(inputs, outputs, 1) if inputs != outputs else nn.Identity()

    def forward(self, x, cond):
        h = self.first(x)
        scale, shift = self.film(F.mish(cond)).unsqueeze(2).chunk(2, dim=1)
        h = self.second(h * (scale + 1) + shift)
        return h + self.skip(x)


def resample(x, length):
    return F.interpolate(x, size=length, mode="linear", align_corners=True)


class TemporalUnet(nn.Module):
    """The anchor net by default; the other shapes, and the global features (joined to the time
    embedding) and local channels (joined to the chain) of `UnetConfig`, for the reference
    values of benches/peer/unet_reference.py."""

    def __init__(self, channels=CHANNELS, dim=DIM, dim_mults=DIM_MULTS, kernel=KERNEL,
                 groups=GROUPS, global_dim=0, local_dim=0):
        super().__init__()
        self.time = nn.Sequential(nn.Linear(dim, 4 * dim), nn.Mish(), nn.Linear(4 * dim, dim))
        cond, widths = dim + global_dim, [dim * m for m in dim_mults]
        block = lambda i, o: ResidualBlock(i, o, cond, kernel, groups)
        state, channels, self.down, self.up = channels, channels + local_dim, nn.ModuleList(), nn.ModuleList()
        for w in widths:
            self.down.append(nn.ModuleList([block(channels, w), block(w, w)]))
            channels = w
        self.middle = nn.ModuleList([block(channels, channels) for _ in range(2)])
        for w in reversed(widths):
            self.up.append(nn.ModuleList([block(channels + w, w), block(w, w)]))
            channels = w
        self.head = nn.Sequential(ConvBlock(dim, dim, kernel, groups), nn.Conv1d(dim, state, 1))
        half = dim // 2
        scale = math.log(10000.0) / (max(half, 2) - 1)
        self.register_buffer("freqs", torch.exp(-scale * torch.arange(half, dtype=torch.float32)))

    def forward(self, x, k, global_features=None, local=None):
        angles = k[:, None] * self.freqs[None, :]
        cond = self.time(torch.cat([angles.sin(), angles.cos()], dim=1))
        if global_features is not None:
            cond = torch.cat([cond, global_features], dim=1)
        skips, h = [], x if local is None else torch.cat([x, local], dim=1)
        for i, (a, b) in enumerate(self.down):
            h = b(a(h, cond), cond)
            skips.append(h)
            if i < len(self.down) - 1:
                h = resample(h, math.ceil(h.shape[2] / 2))
        for block in self.middle:
            h = block(h, cond)
        for a, b in self.up:
            skip = skips.pop()
            if h.shape[2] != skip.shape[2]:
                h = resample(h, skip.shape[2])
            h = b(a(torch.cat([h, skip], dim=1), cond), cond)
        return self.head(h)


# The optimiser settings of the eager ways: AdamW's CPU default, then its two faster paths.
OPTIMISERS = {"for-loop": {}, "foreach": {"foreach": True}, "fused": {"fused": True}}
# The parts of the table: (label, total, the measurement before it), a part being their difference.
PARTS = [("forward + loss", "forward", None), ("backward", "forward_backward", "forward"),
         ("optimiser (AdamW)", "step", "forward_backward"), ("whole step", "step", None),
         ("forward, batch 1, no gradient", "forward_batch1", None)]


class Way:
    """One way of running the step in PyTorch: a copy of `base`, eager or compiled, and its AdamW."""

    def __init__(self, base, optimiser, compiled):
        self.optimiser, self.compiled = optimiser, compiled
        self.net = copy.deepcopy(base)
        self.run = torch.compile(self.net) if compiled else self.net
        self.adamw = torch.optim.AdamW(self.net.parameters(), lr=1e-3, weight_decay=0.0,
                                       **OPTIMISERS[optimiser])

    @property
    def name(self):
        return f"{'compiled' if self.compiled else 'eager'}, {self.optimiser} AdamW"

    def calls(self, data):
        """The four timed calls on `data` = (x, k, target, x1, k1)."""
        x, k, target, x1, k1 = data
        loss = lambda: F.mse_loss(self.run(x, k), target)

        def forward_backward():
            self.net.zero_grad(set_to_none=True)
            loss().backward()

        def step():
            self.adamw.zero_grad(set_to_none=True)
            loss().backward()
            self.adamw.step()

        def forward_batch1():
            with torch.no_grad():
                self.run(x1, k1)

        return {"forward": loss, "forward_backward": forward_backward, "step": step,
                "forward_batch1": forward_batch1}

    def time(self, data, repeats):
        """The median seconds of each call, and the seconds of their first calls (the compile)."""
        calls = self.calls(data)
        began = time.perf_counter()
        for call in calls.values():
            call()
        first = time.perf_counter() - began
        medians = {name: median_seconds(call, 4 * repeats if name == "forward_batch1" else repeats,
                                        warmup=20 if name == "forward_batch1" else 5)
                   for name, call in calls.items()}
        return medians, first


def part(timings, total, before):
    """A part's seconds from `timings` (total minus the measurement before it), None if missing."""
    if timings.get(total) is None or (before and timings.get(before) is None):
        return None
    return timings[total] - (timings[before] if before else 0.0)


def time_ways(base, data, repeats):
    """Every way's timings at the current thread count: {name: timings or the error}, and the
    compiled way's compile seconds (None if it failed)."""
    results, compile_seconds = {}, None
    for optimiser in OPTIMISERS:
        way = Way(base, optimiser, compiled=False)
        try:
            results[way.name], _ = way.time(data, repeats)
        except Exception as error:  # a way PyTorch cannot run here is reported, not dropped
            results[way.name] = error
    eager = {name: t for name, t in results.items() if isinstance(t, dict)}
    if not eager:
        raise RuntimeError(f"every eager way failed: {results}")
    fastest = min(eager, key=lambda name: part(eager[name], "step", "forward_backward"))
    optimiser = fastest.split(", ")[1].split(" ")[0]
    torch._dynamo.reset()
    way = Way(base, optimiser, compiled=True)
    try:
        results[way.name], compile_seconds = way.time(data, repeats)
    except Exception as error:
        results[way.name] = error
    return results, compile_seconds


def print_table(results, ours, threads):
    """The table at `threads`: every PyTorch way, the fastest of them, ours and the ratios."""
    timed = {name: t for name, t in results.items() if isinstance(t, dict)}
    fastest = min(timed, key=lambda name: timed[name]["step"])
    eager = "eager, for-loop AdamW"
    print(f"| part | {' | '.join(results)} | ours (candle) | ours / fastest ({fastest}) | ours / eager |")
    print("|---|" + "---|" * (len(results) + 3))
    ms = lambda s: "missing or stale: run `cargo xtask bench`" if s is None else f"{s * 1e3:.2f} ms"
    for label, total, before in PARTS:
        cells = [ms(part(t, total, before)) if isinstance(t, dict) else "failed"
                 for t in results.values()]
        mine = part(ours, total, before)
        ratio = lambda name: ("" if mine is None or name not in timed
                              else f"{mine / part(timed[name], total, before):.2f}")
        bold = lambda text: f"**{text}**" if label == "whole step" and text else text
        print(f"| {bold(label)} | {' | '.join(cells)} | {ms(mine)} | {bold(ratio(fastest))} | "
              f"{ratio(eager)} |")
    for name, t in results.items():
        if not isinstance(t, dict):
            print(f"\n{name} failed at {threads} thread(s): {type(t).__name__}: {str(t).strip()[:400]}")
    return fastest


def twin_flops(base, data):
    """PyTorch's own count of the twin's forward and backward (FlopCounterMode), in FLOPs."""
    from torch.utils.flop_counter import FlopCounterMode

    x, k, target, _, _ = data
    net = copy.deepcopy(base)
    with FlopCounterMode(display=False) as counter:
        F.mse_loss(net(x, k), target).backward()
    return counter.get_total_flops()


def print_rates(criterion, ours, twin, fastest):
    """The step's achieved rate against the GEMM rate of the same run, ours and PyTorch's fastest."""
    path = os.path.join(criterion.directory, "unet_train", "flops.json")
    if not os.path.exists(path) or os.path.getmtime(path) < criterion.since:
        print("\nstep's rate: no operation count from this run (unet_train/flops.json): run `cargo xtask bench`")
        return
    with open(path) as f:
        flops = json.load(f)
    step = flops["forward"] + flops["backward"] + flops["optimiser"]
    print(f"\nThe step's operations (TemporalUnet::step_flops, the matrix products): {step / 1e9:.3f} GFLOP "
          f"(forward {flops['forward'] / 1e9:.3f}, backward {flops['backward'] / 1e9:.3f}, "
          f"AdamW {flops['optimiser'] / 1e9:.4f}); PyTorch's FlopCounterMode of the twin's forward + "
          f"backward: {twin / 1e9:.3f} GFLOP (the chains' own gradient, which ours counts, left out)")
    print("| threads | GEMM rate (1024³, gemm crate) | ours: step | GFLOP/s | of the GEMM rate | "
          "PyTorch's fastest: step | GFLOP/s | of the GEMM rate |")
    print("|---|---|---|---|---|---|---|---|")
    for threads in (1, 2):
        gemm = criterion.seconds(f"gemm/{threads}")
        mine = ours[threads].get("step")
        if gemm is None or mine is None:
            print(f"| {threads} | missing or stale: run `cargo xtask bench` | | | | | | |")
            continue
        rate = threads * flops["gemm"] / gemm
        name, theirs = fastest[threads]
        print(f"| {threads} | {rate / 1e9:.1f} GFLOP/s | {mine * 1e3:.2f} ms | {step / mine / 1e9:.1f} | "
              f"**{step / mine / rate:.0%}** | {theirs * 1e3:.2f} ms ({name}) | {step / theirs / 1e9:.1f} | "
              f"{step / theirs / rate:.0%} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    timing.add_arguments(parser)
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    criterion = timing.Criterion(args.criterion, args.since)

    torch.manual_seed(0)
    base = TemporalUnet()
    x = torch.randn(BATCH, CHANNELS, LENGTH)
    target = torch.randn(BATCH, CHANNELS, LENGTH)
    k = torch.arange(BATCH, dtype=torch.float32)
    data = (x, k, target, x[:1].clone(), k[:1].clone())
    parameters = sum(p.numel() for p in base.parameters())
    fastest, ours_by_threads = {}, {}
    for threads in (1, 2):
        torch.set_num_threads(threads)
        results, compile_seconds = time_ways(base, data, args.repeats)
        ours = {name: criterion.seconds(f"unet_train/{name}/{threads}")
                for name in ("forward", "forward_backward", "step", "forward_batch1")}
        print(f"\nAnchor net (batch {BATCH}, {CHANNELS} x {LENGTH}, {parameters:,} parameters), "
              f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__} "
              f"({torch.get_num_threads()} threads, kernels {torch.backends.cpu.get_cpu_capability()}), "
              f"{time.strftime('%Y-%m-%d')}")
        name = print_table(results, ours, threads)
        fastest[threads], ours_by_threads[threads] = (name, results[name]["step"]), ours
        if compile_seconds is not None:
            print(f"\ntorch.compile's first calls (compiling the training and the no-gradient graphs), "
                  f"outside the figures above: {compile_seconds:.1f} s at {threads} thread(s)")
    print_rates(criterion, ours_by_threads, twin_flops(base, data), fastest)
    criterion.report()

    torch.set_num_threads(2)
    name = fastest[2][0]
    torch._dynamo.reset()
    way = Way(base, name.split(", ")[1].split(" ")[0], compiled=name.startswith("compiled"))
    step = way.calls(data)["step"]
    for _ in range(5):
        step()
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as profile:
        for _ in range(10):
            step()
    print(f"\nPyTorch's heaviest ops over 10 steps of its fastest way ({name}) at 2 threads "
          "(self CPU time):")
    print(profile.key_averages().table(sort_by="self_cpu_time_total", row_limit=10))


if __name__ == "__main__":
    main()
