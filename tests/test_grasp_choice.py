"""Grasp choice from the belief (skills/grasp_choice.py) on the shipped robots' real geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import ObjectBelief, Pose
from forethought.architecture.interfaces.geometry import quat_from_rpy
from forethought.skills.grasp_choice import (
    candidates_for,
    choose_grasp,
    grasp_at_hand,
    gripper_geometry,
)
from forethought.skills.grasp_planner import CLEARANCE_MARGIN
from forethought.skills.kinematics import kinematics_for
from forethought.skills.posture import solver_for


@pytest.fixture(scope="module")
def robots():
    out = {}
    for name in ("panda", "iiwa_wsg50"):
        emb = load_embodiment(name)
        arm = emb.arms[0].name
        out[name] = (emb, kinematics_for(emb)[arm], emb.gripper_of(arm))
    return out


def belief(shape: str, size: tuple[float, ...], xyz: tuple[float, float, float],
           yaw: float = 0.0, name: str = "thing") -> ObjectBelief:
    return ObjectBelief(name, shape, size, Pose(xyz, quat_from_rpy((0.0, 0.0, yaw))),  # type: ignore[arg-type]
                        0.002, 0.2, 1.0)


def home(kin) -> np.ndarray:
    return np.asarray(kin.arm.home, dtype=float)


POST = belief("box", (0.04, 0.04, 0.10), (0.1, 0.0, 0.05), name="post")
CAN = belief("cylinder", (0.025, 0.08), (0.05, -0.15, 0.04), name="can")


def test_a_post_is_grasped_where_the_palm_clears_it(robots) -> None:
    _, kin, g = robots["panda"]
    geo = gripper_geometry(g)
    c = choose_grasp(kin, g, POST, 0.0, "auto", home(kin), np.zeros(3))
    assert c.status == "ok" and c.grasp is not None and c.grasp.approach == "top"
    # Panda: palm 39.0 mm behind the grasp point; the post's top CLEARANCE_MARGIN below it.
    assert c.grasp.position[2] == pytest.approx(0.10 + CLEARANCE_MARGIN - geo.palm_depth,
                                                abs=1e-9)
    assert c.grasp.position[2] + geo.palm_depth >= 0.10 + CLEARANCE_MARGIN - 1e-9
    assert c.grasp.opening == pytest.approx(0.04 + 2 * 0.01)
    assert c.grasp.approach_axis == pytest.approx([0.0, 0.0, -1.0])
    # The same post on the iiwa's WSG-50 (palm 55 mm): the grasp goes 9 mm above the centre.
    _, kin_i, g_i = robots["iiwa_wsg50"]
    ci = choose_grasp(kin_i, g_i, POST, 0.0, "auto", home(kin_i), np.zeros(3))
    assert ci.grasp is not None
    assert ci.grasp.position[2] == pytest.approx(0.10 + CLEARANCE_MARGIN - 0.055, abs=1e-9)


def test_a_cube_is_grasped_at_its_centre_as_format_v1_assumed(robots) -> None:
    for name in ("panda", "iiwa_wsg50"):
        _, kin, g = robots[name]
        cube = belief("box", (0.05, 0.05, 0.05), (0.1, 0.0, 0.025), yaw=0.3)
        c = choose_grasp(kin, g, cube, 0.0, "auto", home(kin), np.array([0.0, 0.0, 0.12]))
        assert c.grasp is not None
        np.testing.assert_allclose(c.grasp.position, [0.1, 0.0, 0.025], atol=1e-12)
        # It closes across one of the cube's faces (its yaw or a quarter turn on).
        closing = c.grasp.closing_axis
        ang = math.atan2(closing[1], closing[0]) - 0.3
        assert min(abs(math.sin(ang)), abs(math.cos(ang))) < 1e-9


def test_one_pick_keeps_one_grasp_from_approach_to_grasp(robots) -> None:
    """Approach picks a yaw of the can; from the approach posture, descent picks the same."""
    _, kin, g = robots["panda"]
    above = np.array([0.0, 0.0, 0.12])
    first = choose_grasp(kin, g, CAN, 0.0, "auto", home(kin), above)
    assert first.grasp is not None and not first.kept
    solver = solver_for(kin)
    q_above = solver.final_posture(home(kin), first.grasp.position + above,
                                   first.grasp.rotation).q
    # The belief moves 2 mm between the states (a vision update): still the same grasp.
    moved = belief("cylinder", CAN.size, (0.052, -0.149, 0.04), name="can")
    second = choose_grasp(kin, g, moved, 0.0, "auto", q_above, np.zeros(3))
    assert second.kept and second.grasp is not None
    np.testing.assert_allclose(second.grasp.rotation, first.grasp.rotation, atol=1e-12)
    q_at = solver.final_posture(q_above, second.grasp.position, second.grasp.rotation).q
    tip, r_tip = kin.fk(q_at)
    at_hand = grasp_at_hand(candidates_for(moved, gripper_geometry(g), 0.0, "auto"), tip, r_tip)
    assert at_hand is not None
    np.testing.assert_allclose(at_hand.rotation, first.grasp.rotation, atol=1e-12)
    # Without the commitment, ranking from the descent's start would be free to differ; the
    # candidate set has 8 top yaws, so agreeing by chance is not what this test shows.
    assert sum(c.approach == "top" for c in candidates_for(moved, gripper_geometry(g), 0.0,
                                                            "auto")) == 8


def test_side_grasps_on_request(robots) -> None:
    _, kin, g = robots["panda"]
    c = choose_grasp(kin, g, POST, 0.0, "side", home(kin), np.zeros(3))
    assert c.grasp is not None and c.grasp.approach == "side"
    assert abs(c.grasp.approach_axis[2]) < 1e-9  # horizontal
    # It closes across the post's 4 cm, at the post's centre height.
    assert c.grasp.width == pytest.approx(0.04) and c.grasp.position[2] == pytest.approx(0.05)


def test_what_no_grasp_fits_says_why(robots) -> None:
    _, kin, g = robots["panda"]
    wide = belief("box", (0.12, 0.12, 0.05), (0.1, 0.0, 0.025), name="crate")
    c = choose_grasp(kin, g, wide, 0.0, "auto", home(kin), np.zeros(3))
    assert c.status == "no_fit" and c.grasp is None
    assert c.message.startswith("no grasp fits: 'crate' (box 120, 120, 50 mm) is 120 mm across "
                              "at its narrowest horizontal width, wider than the gripper opens")
    big_ball = belief("sphere", (0.05,), (0.1, 0.0, 0.05), name="ball")
    c = choose_grasp(kin, g, big_ball, 0.0, "auto", home(kin), np.zeros(3))
    assert c.status == "no_fit"
    assert "100 mm across at its narrowest horizontal width, wider than the gripper opens " \
        "(80 mm)" in c.message
    # The 110 mm WSG-50 takes the 100 mm ball.
    _, kin_i, g_i = robots["iiwa_wsg50"]
    assert choose_grasp(kin_i, g_i, big_ball, 0.0, "auto", home(kin_i), np.zeros(3)).status \
        == "ok"
    plate = belief("box", (0.04, 0.04, 0.005), (0.1, 0.0, 0.0025), name="plate")
    c = choose_grasp(kin, g, plate, 0.0, "auto", home(kin), np.zeros(3))
    assert c.status == "no_fit" and "the pads cannot overlap 'plate'" in c.message


def test_out_of_reach_is_unreachable_not_a_tip_error(robots) -> None:
    _, kin, g = robots["panda"]
    far = belief("cylinder", (0.025, 0.08), (0.95, 0.0, 0.04), name="can")
    c = choose_grasp(kin, g, far, 0.0, "auto", home(kin), np.zeros(3))
    assert c.status == "unreachable" and c.grasp is None
    assert c.message.startswith("unreachable: no posture reaches any of the 16 grasps that fit "
                                "'can'")


def test_a_bad_choice_is_named() -> None:
    emb = load_embodiment("panda")
    kin = kinematics_for(emb)["arm"]
    with pytest.raises(ValueError, match="grasp: expected one of auto, top, side, got 'topp'"):
        choose_grasp(kin, emb.gripper_of("arm"), POST, 0.0, "topp", home(kin),  # type: ignore[arg-type]
                     np.zeros(3))


def test_a_top_grasp_across_a_box_is_the_top_down_pose_reach_used_before() -> None:
    """Closing across a box's y axis at yaw ψ is exactly grasp_rotation(ψ), for any ψ."""
    from forethought.skills.posture import grasp_rotation

    geo = gripper_geometry(load_embodiment("panda").gripper_of("arm"))
    for yaw in (-3.0, -1.2, 0.0, 0.3, 1.5, 2.9):
        cube = belief("box", (0.05, 0.05, 0.05), (0.1, 0.0, 0.025), yaw=yaw)
        tops = [g for g in candidates_for(cube, geo, 0.0, "top")]
        old = grasp_rotation(yaw)
        assert any(np.allclose(g.rotation, old, atol=1e-12) for g in tops) or any(
            np.allclose(g.rotation, grasp_rotation(yaw + math.pi), atol=1e-12) for g in tops)
        for g in tops:  # every top frame is right-handed, z down
            assert np.linalg.det(g.rotation) == pytest.approx(1.0)
            assert g.approach_axis == pytest.approx([0.0, 0.0, -1.0])
