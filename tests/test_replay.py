"""The replay page renders the scene in a real (headless) browser."""

import json
import shutil
import subprocess

import numpy as np
import pytest
from matplotlib import image

from tamp_tether.export.planfile import plan_to_dict
from tamp_tether.timing.schedule import time_plan
from tamp_tether.viewer.replay import write_replay

#: the tests of the shared plans read task iii's (see conftest.py)
pytestmark = pytest.mark.tasks("iii")

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                  "--enable-unsafe-swiftshader", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run",
                  "--window-size=1000,700", "--virtual-time-budget=8000"]


def test_replay_renders_robots_tool_and_cable(solutions, tmp_path):
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.fail("chromium is not installed (the README's test command installs it)")
    sol = solutions["iii"]
    page = write_replay(sol.scenario, plan_to_dict(sol, time_plan(sol)), tmp_path / "r.html",
                        fps=2.0)
    text = page.read_text()
    assert "src=\"http" not in text and "src='http" not in text  # opens with no network
    assert "cable hold with assistant" in text  # the timeline names the actions
    shot = tmp_path / "shot.png"
    subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'profile'}",
                    f"--screenshot={shot}", page.resolve().as_uri()],
                   check=True, capture_output=True, timeout=120)
    img = image.imread(shot)[..., :3]
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    cable = (g > r + 0.15) & (g > b + 0.1)  # the green cable (clearance >= 1 cm)
    tool = (r < 0.25) & (g < 0.25) & (b < 0.25)  # the dark tool
    robots = (np.abs(r - g) < 0.08) & (np.abs(g - b) < 0.1) & (r > 0.45)  # grey-ish bodies
    assert cable.sum() > 30 and tool.sum() > 30 and robots.sum() > 2000, (
        cable.sum(), tool.sum(), robots.sum())


def _orange(shot) -> int:
    img = image.imread(shot)[..., :3]
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(((r > 0.8) & (g > 0.45) & (g < 0.75) & (b < 0.25)).sum())


def test_links_under_their_margin_are_drawn_orange(solutions, tmp_path):
    """The plan's own margins: no link under them, nothing orange. The same plan saying
    it kept 5 cm between a robot's own links: the arms hang 2-5 cm beside the torso at
    home, so the first frame draws them orange, and the caption names the closest pair."""
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.fail("chromium is not installed (the README's test command installs it)")
    sol = solutions["iii"]
    plan = plan_to_dict(sol, time_plan(sol))
    wide = json.loads(json.dumps(plan))
    wide["metrics"]["clearance_margins"]["robot_self"] = 0.05
    counts, texts = [], []
    for name, p in (("kept", plan), ("wide", wide)):
        page = write_replay(sol.scenario, p, tmp_path / f"{name}.html", fps=1.0)
        texts.append(page.read_text())
        shot = tmp_path / f"{name}.png"
        subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / name}",
                        f"--screenshot={shot}", page.resolve().as_uri()],
                       check=True, capture_output=True, timeout=120)
        counts.append(_orange(shot))
    assert "robot–self 3 mm" in texts[0] and "no link under its margin" in texts[0]
    assert "robot–self 50 mm" in texts[1] and "robot–self: " in texts[1]
    assert counts[0] < 500 < 5000 < counts[1], counts


def test_keyframe_strip_has_a_picture_per_action(solutions, tmp_path):
    from tamp_tether.viewer.keyframes import write_keyframes

    sol = solutions["iii"]
    plan = plan_to_dict(sol, time_plan(sol))
    png = write_keyframes(sol.scenario, plan, tmp_path / "k.png", cols=3)
    img = image.imread(png)[..., :3]
    rows = -(-len(plan["actions"]) // 3)
    assert img.shape[0] == pytest.approx(rows * 450, abs=2) and img.shape[1] == 3 * 450
    # a cable (green, paler where the robots' translucent links cover it) in every
    # picture, none in the empty cells of the last row
    green = (img[..., 1] > img[..., 0] + 0.08) & (img[..., 1] > img[..., 2] + 0.05)
    cells = [green[r * 450:(r + 1) * 450, c * 450:(c + 1) * 450].sum()
             for r in range(rows) for c in range(3)]
    n = len(plan["actions"])
    assert min(cells[:n]) > 50 and not any(cells[n:]), cells
