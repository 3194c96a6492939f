"""The PyTorch twin of the anchor net of crates/diffusion/benches/train_step.rs, timed side by
side with it.

The same network as `subdiff_diffusion::TemporalUnet` with no conditioning but the time step:
dim 32, dim_mults (1, 2, 4), kernel 5, GroupNorm with 8 groups, Mish, 30 channels; residual
blocks Conv1d-GroupNorm-Mish with FiLM (scale and shift) from the time embedding; linear
resampling between levels (length L down to ceil(L/2), back up to exactly L). A step is the
same too: chains [32, 30, 16], MSE against a fixed target, AdamW (lr 2e-4, weight decay 0).

Prints, at 1 and 2 threads (`torch.set_num_threads`), the median forward (with the loss),
forward + backward and whole-step times and the batch-1 forward (no gradient), the table
against the criterion estimates of the same `cargo xtask bench` run
(`unet_train/<part>/<threads>`), and the heaviest ops of a step (torch.profiler).
"""

import argparse
import math
import os
import platform
import time

import torch
import torch.nn.functional as F
from torch import nn

from timing import criterion_seconds, median_seconds

BATCH, CHANNELS, LENGTH = 32, 30, 16
DIM, DIM_MULTS, KERNEL, GROUPS = 32, (1, 2, 4), 5, 8


class ConvBlock(nn.Module):
    def __init__(self, inputs, outputs):
        super().__init__()
        self.conv = nn.Conv1d(inputs, outputs, KERNEL, padding=KERNEL // 2)
        self.norm = nn.GroupNorm(GROUPS, outputs)

    def forward(self, x):
        return F.mish(self.norm(self.conv(x)))


class ResidualBlock(nn.Module):
    def __init__(self, inputs, outputs, cond):
        super().__init__()
        self.first = ConvBlock(inputs, outputs)
        self.second = ConvBlock(outputs, outputs)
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
    def __init__(self):
        super().__init__()
        self.time = nn.Sequential(nn.Linear(DIM, 4 * DIM), nn.Mish(), nn.Linear(4 * DIM, DIM))
        widths = [DIM * m for m in DIM_MULTS]
        channels, self.down, self.up = CHANNELS, nn.ModuleList(), nn.ModuleList()
        for w in widths:
            self.down.append(nn.ModuleList([ResidualBlock(channels, w, DIM), ResidualBlock(w, w, DIM)]))
            channels = w
        self.middle = nn.ModuleList([ResidualBlock(channels, channels, DIM) for _ in range(2)])
        for w in reversed(widths):
            self.up.append(nn.ModuleList([ResidualBlock(channels + w, w, DIM), ResidualBlock(w, w, DIM)]))
            channels = w
        self.head = nn.Sequential(ConvBlock(DIM, DIM), nn.Conv1d(DIM, CHANNELS, 1))
        half = DIM // 2
        scale = math.log(10000.0) / (max(half, 2) - 1)
        self.register_buffer("freqs", torch.exp(-scale * torch.arange(half, dtype=torch.float32)))

    def forward(self, x, k):
        angles = k[:, None] * self.freqs[None, :]
        cond = self.time(torch.cat([angles.sin(), angles.cos()], dim=1))
        skips, h = [], x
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


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--criterion", required=True, help="criterion's output folder")
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()

    torch.manual_seed(0)
    net = TemporalUnet()
    x = torch.randn(BATCH, CHANNELS, LENGTH)
    target = torch.randn(BATCH, CHANNELS, LENGTH)
    k = torch.arange(BATCH, dtype=torch.float32)
    x1, k1 = x[:1].clone(), k[:1].clone()
    optimizer = torch.optim.AdamW(net.parameters(), lr=2e-4, weight_decay=0.0)
    loss = lambda: F.mse_loss(net(x, k), target)

    def step():
        optimizer.zero_grad(set_to_none=True)
        loss().backward()
        optimizer.step()

    def forward_backward():
        net.zero_grad(set_to_none=True)
        loss().backward()

    def forward_batch1():
        with torch.no_grad():
            net(x1, k1)

    parameters = sum(p.numel() for p in net.parameters())
    for threads in (1, 2):
        torch.set_num_threads(threads)
        peer = {
            "forward": median_seconds(loss, args.repeats, warmup=5),
            "forward_backward": median_seconds(forward_backward, args.repeats, warmup=5),
            "step": median_seconds(step, args.repeats, warmup=5),
            "forward_batch1": median_seconds(forward_batch1, 4 * args.repeats, warmup=20),
        }
        ours = {name: criterion_seconds(args.criterion, f"unet_train/{name}/{threads}") for name in peer}
        print(f"\nAnchor net (batch {BATCH}, {CHANNELS} x {LENGTH}, {parameters:,} parameters), "
              f"{platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__} "
              f"({torch.get_num_threads()} threads, kernels {torch.backends.cpu.get_cpu_capability()}), "
              f"{time.strftime('%Y-%m-%d')}")
        print("| part | PyTorch | candle (ours) | ours / PyTorch |")
        print("|---|---|---|---|")
        parts = [("forward + loss", "forward", None), ("backward", "forward_backward", "forward"),
                 ("optimiser (AdamW)", "step", "forward_backward"), ("whole step", "step", None),
                 ("forward, batch 1, no gradient", "forward_batch1", None)]
        for label, total, before in parts:
            theirs = peer[total] - (peer[before] if before else 0.0)
            if ours[total] is None or (before and ours[before] is None):
                print(f"| {label} | {theirs * 1e3:.2f} ms | missing: run `cargo xtask bench` first | |")
                continue
            mine = ours[total] - (ours[before] if before else 0.0)
            print(f"| {label} | {theirs * 1e3:.2f} ms | {mine * 1e3:.2f} ms | {mine / theirs:.2f} |")

    torch.set_num_threads(2)
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as profile:
        for _ in range(10):
            step()
    print("\nPyTorch's heaviest ops over 10 steps at 2 threads (self CPU time):")
    print(profile.key_averages().table(sort_by="self_cpu_time_total", row_limit=10))


if __name__ == "__main__":
    main()
