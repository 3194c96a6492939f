"""Timings for the peer tables: the peer's own (a median over repeats), and ours (the criterion
results of the same `cargo xtask bench` run, never older ones)."""

import json
import os
import statistics
import sys
import time


def median_seconds(run, repeats, warmup):
    """The median wall time of `run()` over `repeats` calls, after `warmup` untimed ones."""
    for _ in range(warmup):
        run()
    seconds = []
    for _ in range(repeats):
        began = time.perf_counter()
        run()
        seconds.append(time.perf_counter() - began)
    return statistics.median(seconds)


def add_arguments(parser):
    """The options every peer takes: where criterion wrote, and since when its results count."""
    parser.add_argument("--criterion", required=True, help="criterion's output folder")
    parser.add_argument("--since", type=float, required=True,
                        help="Unix time the run began: criterion results older than it are refused")


class Criterion:
    """The criterion results of this run: a result written before `since` (a Unix time) is
    refused as stale, so that a fresh peer timing is never paired with an old one of ours."""

    def __init__(self, directory, since):
        self.directory, self.since, self.refused = directory, since, []

    def seconds(self, bench):
        """The median time of criterion benchmark `bench` in this run, or None if it did not
        run in it (missing, or stale)."""
        path = os.path.join(self.directory, *bench.split("/"), "new", "estimates.json")
        try:
            if os.path.getmtime(path) < self.since:
                self.refused.append(bench)
                return None
            with open(path) as f:
                return json.load(f)["median"]["point_estimate"] * 1e-9
        except FileNotFoundError:
            return None

    def report(self):
        """Says which results were refused as stale, on stderr."""
        if self.refused:
            began = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(self.since))
            print(f"peer: refused {len(self.refused)} criterion results older than this run "
                  f"(began {began}), e.g. {self.refused[0]}: run `cargo xtask bench`, which "
                  "times both sides in one command", file=sys.stderr)
