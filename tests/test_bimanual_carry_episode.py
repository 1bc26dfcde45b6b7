"""bimanual_carry.xml end to end on dual_panda: predicted, acted over the bus, perceived.

Slow (one episode, about 35 s on a loaded 2-core box; it used to run twice, here
and in tests/test_two_hands_e2e.py): the task succeeds with no surprise, the
box ends on the goal resting level in the acting world, both hands lifted it
and the wrists weighed it, and the carrying figures of issue 8's done-when are
read from the trace's signals (the acted ``carry`` and ``set_down`` states):
relative drift <= 2 mm and 1 deg, tilt <= 2 deg, internal force < 10 N.
"""

from __future__ import annotations

import numpy as np
import pytest

from forethought.architecture.interfaces.geometry import GRAVITY, quat_to_matrix
from forethought.architecture.runner import load_all, local_robot, run_episode
from forethought.architecture.trace import read_trace

pytestmark = pytest.mark.slow


def test_bimanual_carry_on_dual_panda_succeeds_level_and_unsurprised(tmp_path):
    loaded = load_all("bimanual_carry", "dual_panda", "nominal")
    goal = np.asarray(loaded.task.scene.marker("goal").pose.position)
    trace = tmp_path / "carry.jsonl"
    with local_robot(loaded, seed=0) as (_bus, robot, timed):
        world = timed.inner  # the acting (simulated real) world, in this process
        start = np.asarray(world.object_pose("box").position)
        result = run_episode(loaded, robot, seed=0, trace_path=trace)
        pose = world.object_pose("box")
    assert result.success and result.fault is None, result
    assert result.surprises == [], [s.as_dict() for s in result.surprises]
    end = np.asarray(pose.position)
    assert np.linalg.norm(end[:2] - start[:2]) > 0.28, "carried across the table"
    assert np.linalg.norm(end[:2] - goal[:2]) < 0.02
    assert end[2] == pytest.approx(start[2], abs=0.004), "resting on the table again"
    assert np.degrees(np.arccos(quat_to_matrix(pose.orientation)[2, 2])) < 2.0
    events = read_trace(trace).events
    acted = {e["path"]: e["signals"] for e in events
             if e["event"] == "outcome" and not e["skipped"]}
    assert [e["path"] for e in events if e["event"] == "prediction"] == list(acted)
    # Both hands lifted it: the box rose with the lift, and the two wrists together weigh it.
    lift = acted["lift"]
    assert lift["object_position:box"][2] - acted["grasp"]["object_position:box"][2] > 0.04
    weight = loaded.task.scene.object("box").mass * GRAVITY
    assert lift["skill:load"] == pytest.approx(weight, rel=0.05)
    # Each hand carries a part; not the half a symmetric grasp suggests: the split between two
    # stiff grips is statically indeterminate (bimanual_lift.MIN_SHARE's note).
    share = lift["skill:load_share"]
    assert 0.1 <= share <= 0.9, share
    for state in ("carry", "set_down"):
        s = acted[state]
        assert s["skill:drift_translation"] <= 2.0, (state, s)
        assert s["skill:drift_rotation"] <= 1.0, (state, s)
        assert s["skill:tilt"] <= 2.0, (state, s)
        assert s["skill:internal_force"] < 10.0, (state, s)
    assert np.linalg.norm(np.asarray(acted["carry"]["skill:object_position"])[:2]
                          - goal[:2]) < 0.02
