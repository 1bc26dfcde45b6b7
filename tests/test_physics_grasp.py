"""A scripted Panda grasp in PhysicsWorld: approach, close with 20 N, lift, carry, release.

The joint targets come from the world's own IK (test code only) and pass
the control arbitrator like any skill's commands.
"""

from __future__ import annotations

import numpy as np
import pytest
from _panda_spec import cube, move_tip, panda_spec, periods

from forethought.architecture.interfaces import GripperCommand, RobotCommand, RobotState, SceneSpec
from forethought.architecture.interfaces.geometry import quat_to_matrix
from forethought.simulator.physics import PhysicsWorld

SPEC = panda_spec()
G = 9.81
CUBE_XY = (0.1, 0.0)


def in_hand(w: PhysicsWorld) -> np.ndarray:
    """The cube's position in the tip frame, m (3,)."""
    tip = w.tip_pose("arm")
    r = quat_to_matrix(tip.orientation)
    return r.T @ (np.array(w.object_pose("cube").position) - np.array(tip.position))


def approach_and_close(w: PhysicsWorld, force: float) -> tuple[RobotState, RobotState]:
    """Hand above the cube, down around it, close; returns (state before closing, after)."""
    x, y = CUBE_XY
    move_tip(w, (x, y, 0.12), 1.5)
    before = move_tip(w, (x, y, 0.02), 1.0)
    after = w.step(RobotCommand(grippers={"arm": GripperCommand(0.0, 0.05, force)}), periods(1.0))
    return before, after


def test_grasp_lift_and_carry_without_slip() -> None:
    with PhysicsWorld(SPEC, SceneSpec(objects=(cube(x=CUBE_XY[0], y=CUBE_XY[1], mass=0.5),))) as w:
        z0 = w.object_pose("cube").position[2]
        before, closed = approach_and_close(w, force=20.0)
        assert before.grippers["arm"].tactile == (0.0, 0.0)  # around the cube, not touching it
        g = closed.grippers["arm"]
        assert g.width == pytest.approx(0.04, abs=2e-3)
        assert min(g.tactile) > 10.0
        assert w.held_objects("arm") == {"cube"}
        rel0 = in_hand(w)
        assert np.linalg.norm(rel0[:2]) < 0.01  # the cube sits between the fingers

        # Lift 0.15 m, then carry 0.2 m sideways (~3 s), checking slip every period.
        x, y = CUBE_XY
        slips: list[float] = []
        loads: list[float] = []

        def record_slip() -> None:
            slips.append(float(np.linalg.norm(in_hand(w) - rel0)))
            loads.append(float(w.read_state().arms["arm"].wrist_wrench[2]))

        move_tip(w, (x, y, 0.17), 1.5, settle_time=0.0, each=record_slip)
        move_tip(w, (x, y + 0.2, 0.17), 1.5, settle_time=0.0, each=record_slip)
        held = w.step(None, periods(0.5))
        per_move = periods(1.5)
        assert len(slips) == 2 * per_move
        assert w.object_pose("cube").position[2] - z0 > 0.1
        assert np.linalg.norm(in_hand(w) - rel0) < 0.01
        assert max(slips) < 0.01
        assert w.held_objects("arm") == {"cube"}
        assert w.contacts("cube") == {"arm.finger"}

        # The wrist feels the 0.5 kg load: the vertical force grows by m g, downwards.
        df = held.arms["arm"].wrist_wrench[:3] - before.arms["arm"].wrist_wrench[:3]
        assert df[2] == pytest.approx(-0.5 * G, abs=0.3)
        assert np.linalg.norm(df[:2]) < 0.3
        # While carrying (peak acceleration ~0.4 m/s^2 on 1.5 kg) the load stays near m g;
        # the first periods (0.05 s) of each move start it with a jerk (IK restarts from a new
        # seed).
        static = held.arms["arm"].wrist_wrench[2]
        jerk = periods(0.05)
        carried = loads[jerk:per_move] + loads[per_move + jerk :]
        assert max(abs(f - static) for f in carried) < 1.0

        # Opening drops it onto the table.
        w.step(RobotCommand(grippers={"arm": GripperCommand(0.08, 0.1, 20.0)}), periods(1.5))
        assert w.held_objects("arm") == set()
        assert w.object_pose("cube").position[2] == pytest.approx(z0, abs=2e-3)


def test_weak_grip_on_a_heavy_slippery_cube_slips() -> None:
    # 2 N per finger, combined friction 1.5 x 0.1: at most 0.6 N of friction against 19.6 N.
    slippery = cube(x=CUBE_XY[0], y=CUBE_XY[1], mass=2.0, friction=0.1)
    with PhysicsWorld(SPEC, SceneSpec(objects=(slippery,))) as w:
        z0 = w.object_pose("cube").position[2]
        approach_and_close(w, force=2.0)
        assert w.held_objects("arm") == {"cube"}
        move_tip(w, (CUBE_XY[0], CUBE_XY[1], 0.17), 1.5)
        assert w.object_pose("cube").position[2] < z0 + 0.01
        assert w.contacts("cube") >= {"table"}
