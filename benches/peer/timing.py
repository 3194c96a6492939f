"""Timings for the peer tables: the peer's own (a median over repeats), and ours (the criterion
results of the same `cargo xtask bench` run)."""

import json
import os
import statistics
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


def criterion_seconds(directory, bench):
    """The median time of a criterion benchmark of this run, or None if it did not run."""
    path = os.path.join(directory, *bench.split("/"), "new", "estimates.json")
    try:
        with open(path) as f:
            return json.load(f)["median"]["point_estimate"] * 1e-9
    except FileNotFoundError:
        return None
