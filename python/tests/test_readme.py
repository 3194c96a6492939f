"""The README's example runs as written and does what it says."""

import pathlib
import re

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_the_readme_mppi_example_drags_the_rope_end_near_its_target(monkeypatch, capsys):
    readme = (ROOT / "python" / "README.md").read_text()
    example = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    monkeypatch.chdir(ROOT)
    scope = {}
    exec(compile(example, "README.md", "exec"), scope)
    remaining = np.linalg.norm(scope["data"].site_xpos[scope["tip"]] - scope["target"])
    assert remaining < 0.03, f"{remaining * 100:.1f} cm left of 10"
    assert "cm from the target" in capsys.readouterr().out


def test_the_readme_environment_example_runs(monkeypatch):
    readme = (ROOT / "python" / "README.md").read_text()
    example = re.findall(r"```python\n(.*?)```", readme, re.S)[1]
    scope = {}
    exec(compile(example, "README.md", "exec"), scope)
    assert scope["frame"].shape == (480, 480, 3)
    assert scope["info"]["distance_cm"] > 50.0


def test_the_readme_planner_example_runs():
    readme = (ROOT / "python" / "README.md").read_text()
    example = re.findall(r"```python\n(.*?)```", readme, re.S)[2]
    scope = {}
    exec(compile(example, "README.md", "exec"), scope)
    assert scope["step"]["chain"].shape[1:] == (10, 3)
