"""Reading the criterion results of the same `cargo xtask bench` run, for the peer tables."""

import json
import os


def criterion_seconds(directory, bench):
    """The median time of a criterion benchmark of this run, or None if it did not run."""
    path = os.path.join(directory, *bench.split("/"), "new", "estimates.json")
    try:
        with open(path) as f:
            return json.load(f)["median"]["point_estimate"] * 1e-9
    except FileNotFoundError:
        return None
