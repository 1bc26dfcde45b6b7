"""bimanual_carry.xml on dual_panda under unforeseen_obstacle, end to end (issue 8).

Slow (one episode, about 30 s on a loaded 2-core box). Reality holds a mug beside the
carry path that the task does not declare. Checked, from the trace and from the acting
(simulated real) world itself:

* the level-3 surprise ``object_visible:mug`` (an object the belief does not hold),
  and no surprise of a lower level;
* the belief holds the mug afterwards: the update adds it, and every later
  prediction (made in the belief) sees it where it really stands;
* the carry's ``clearance`` signal (arm and box spheres, a lower bound) is at least
  12 cm, and so is the true least distance between the mug and the robot's links or
  the box, measured with PyBullet in the acting world after every period of the
  episode (grasp and set-down included);
* the carry deflected: its path rose over the mug's side (the box was higher than
  where the lift left it);
* the task succeeds, the box rests on its goal in the acting world, and the mug has
  not moved.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from forethought.architecture.runner import load_all, local_robot, run_episode
from forethought.architecture.trace import read_trace

pytestmark = pytest.mark.slow


class Probe:
    """The acting world, recording the least distance of the mug from robot and box."""

    def __init__(self, world: Any) -> None:
        self.world = world
        self.least = float("inf")
        self.box_top = -float("inf")

    def __getattr__(self, name: str) -> Any:
        return getattr(self.world, name)

    def step(self, command: Any, n: int = 1) -> Any:
        out = self.world.step(command, n)
        w = self.world
        mug = w._objects["mug"].body
        others = [*w._robot_bodies, w._objects["box"].body]
        for b in others:
            for p in w.client.getClosestPoints(mug, b, 0.3):
                self.least = min(self.least, float(p[8]))
        self.box_top = max(self.box_top, w.object_pose("box").position[2])
        return out


def test_carry_sees_the_mug_adds_it_and_deflects_around_it(tmp_path):
    loaded = load_all("bimanual_carry", "dual_panda", "unforeseen_obstacle")
    goal = np.asarray(loaded.task.scene.marker("goal").pose.position)
    trace = tmp_path / "obstacle.jsonl"
    with local_robot(loaded, seed=0) as (_bus, robot, timed):
        probe = Probe(timed.inner)
        timed.inner = probe
        mug0 = np.asarray(probe.world.object_pose("mug").position)
        result = run_episode(loaded, robot, seed=0, trace_path=trace)
        box = np.asarray(probe.world.object_pose("box").position)
        mug1 = np.asarray(probe.world.object_pose("mug").position)
    assert result.success and result.fault is None, result
    levels = [(s.level, s.channel) for s in result.surprises]
    assert levels == [(3, "object_visible:mug")], [s.as_dict() for s in result.surprises]
    events = read_trace(trace).events
    (added,) = [e for e in events if e["event"] == "belief_update" and e["how"] == "added"]
    assert added["object"] == "mug"
    seen_in = added["path"]
    # Every prediction after the surprise is made in a belief that holds the mug.
    preds = [e for e in events if e["event"] == "prediction"]
    k = next(i for i, e in enumerate(preds) if e["path"] == seen_in)
    for e in preds[k + 1:]:
        assert e["signals"]["object_visible:mug"] is True, e["path"]
        where = np.asarray(e["signals"]["object_position:mug"])
        assert np.linalg.norm(where - mug0) < 0.01, (e["path"], where, mug0)
    acted = {e["path"]: e["signals"] for e in events if e["event"] == "outcome"}
    assert acted["carry"]["skill:clearance"] >= 0.12, acted["carry"]
    assert acted["set_down"]["skill:clearance"] >= 0.12, acted["set_down"]
    assert probe.least >= 0.12, f"true clearance {probe.least * 100:.1f} cm"
    # Deflected: the lift leaves the box's centre 5 cm up (0.09 m); the carry took it over.
    assert probe.box_top > 0.09 + 0.05, probe.box_top
    assert np.linalg.norm(box[:2] - goal[:2]) < 0.02, box
    assert box[2] == pytest.approx(0.04, abs=0.004), "resting on the table"
    assert np.linalg.norm(mug1 - mug0) < 1e-6
