"""skills.grasp_planner: candidate grasps from shape, size and pose, for parallel grippers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forethought.skills.grasp_planner import (
    CLEARANCE_MARGIN,
    Grasp,
    GripperGeometry,
    grasp_candidates,
    rank_grasps,
)
from forethought.skills.posture import grasp_rotation

# Roughly a Panda hand and a WSG-50 (m); the planner is tested on both.
PANDA = GripperGeometry(min_width=0.0, max_width=0.08, palm_depth=0.045, finger_reach=0.007,
                        pad_length=0.02, finger_width=0.02)
WSG = GripperGeometry(min_width=0.0, max_width=0.11, palm_depth=0.06, finger_reach=0.005,
                      pad_length=0.03, finger_width=0.025)
UP = (0.0, 0.0, 0.0, 1.0)


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def assert_rotation(r: np.ndarray) -> None:
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-9)
    assert np.linalg.det(r) == pytest.approx(1.0)


def top(grasps: list[Grasp]) -> list[Grasp]:
    return [g for g in grasps if g.approach == "top"]


def side(grasps: list[Grasp]) -> list[Grasp]:
    return [g for g in grasps if g.approach == "side"]


def test_a_cube_is_grasped_from_the_top_at_its_centre_across_either_face() -> None:
    gs = grasp_candidates("box", (0.05, 0.05, 0.05), (0.1, 0.0, 0.025), UP, PANDA)
    tops = top(gs)
    assert len(tops) == 2
    for g in tops:
        assert_rotation(g.rotation)
        assert np.allclose(g.approach_axis, (0, 0, -1))
        assert np.allclose(g.position, (0.1, 0.0, 0.025))
        assert g.width == pytest.approx(0.05) and g.opening == pytest.approx(0.07)
        assert g.palm_clearance == pytest.approx(0.045 - 0.025)
        assert g.com_offset == pytest.approx(0.0)
    closing = {tuple(np.round(np.abs(g.closing_axis), 9)) for g in tops}
    assert closing == {(1.0, 0.0, 0.0), (0.0, 1.0, 0.0)}
    # Side grasps from the four faces, at the centre's height.
    assert len(side(gs)) == 4
    for g in side(gs):
        assert_rotation(g.rotation)
        assert abs(g.approach_axis[2]) < 1e-9 and g.position[2] == pytest.approx(0.025)


def test_a_post_is_grasped_high_enough_for_the_palm_to_clear_its_top() -> None:
    # 4 x 4 x 10 cm: at its centre the palm would press the top (the failure of issue 7).
    gs = top(grasp_candidates("box", (0.04, 0.04, 0.10), (0.2, 0.1, 0.05), UP, PANDA))
    assert gs
    for g in gs:
        top_z = 0.10
        palm_z = g.position[2] + PANDA.palm_depth
        assert palm_z >= top_z + CLEARANCE_MARGIN - 1e-12
        assert g.palm_clearance == pytest.approx(CLEARANCE_MARGIN)
        assert g.position[2] == pytest.approx(0.055 + CLEARANCE_MARGIN)
        assert g.overlap >= 0.01
    # The WSG-50's longer fingers reach deeper: nearer the centre of mass.
    wsg = top(grasp_candidates("box", (0.04, 0.04, 0.10), (0.2, 0.1, 0.05), UP, WSG))
    rise = max(0.0, 0.05 + CLEARANCE_MARGIN - WSG.palm_depth)
    assert wsg[0].position[2] == pytest.approx(0.05 + rise)
    assert wsg[0].position[2] < gs[0].position[2]
    assert wsg[0].com_offset == pytest.approx(rise)


def test_the_top_grasp_matches_reachs_rotation_convention() -> None:
    yaw = 0.3
    gs = top(grasp_candidates("box", (0.05, 0.03, 0.05), (0.0, 0.0, 0.025), yaw_quat(yaw), PANDA))
    # Only across the 3 cm side? No: both fit the 8 cm opening; the one closing along the
    # box's y axis is the reach convention at the box's yaw.
    r = grasp_rotation(yaw)
    assert any(np.allclose(g.rotation, r) or np.allclose(g.rotation, r @ np.diag([-1, -1, 1]))
               for g in gs)
    widths = sorted(g.width for g in gs)
    assert widths == pytest.approx([0.03, 0.05])


def test_only_widths_that_fit_the_opening_are_offered() -> None:
    gs = grasp_candidates("box", (0.10, 0.04, 0.05), (0.0, 0.0, 0.025), UP, PANDA)
    assert {round(g.width, 9) for g in gs} == {0.04}
    assert all(abs(g.closing_axis[1]) == pytest.approx(1.0) for g in gs)
    assert grasp_candidates("box", (0.10, 0.10, 0.05), (0.0, 0.0, 0.025), UP, PANDA) == []
    # ...but the wider WSG-50 takes a 10 cm box.
    assert grasp_candidates("box", (0.10, 0.10, 0.05), (0.0, 0.0, 0.025), UP, WSG)


def test_an_upright_can_allows_every_yaw_and_every_side() -> None:
    gs = grasp_candidates("cylinder", (0.025, 0.08), (0.1, -0.1, 0.04), UP, PANDA,
                          rotation_steps=6)
    tops, sides = top(gs), side(gs)
    assert len(tops) == 6 and len(sides) == 6
    yaws = sorted(math.atan2(-g.closing_axis[0], g.closing_axis[1]) % math.pi for g in tops)
    assert np.allclose(np.diff(yaws), math.pi / 6)
    for g in sides:
        # The tip points at the axis, the fingers close along the tangent.
        to_axis = np.array([0.1, -0.1]) - g.position[:2]
        assert np.cross(np.append(to_axis, 0.0), g.approach_axis)[2] == pytest.approx(0.0,
                                                                                    abs=1e-9)
        assert abs(g.closing_axis[2]) < 1e-9
        assert g.width == pytest.approx(0.05)


def test_a_lying_can_is_grasped_across_its_axis_only() -> None:
    lying = (0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4))  # axis along world x
    gs = top(grasp_candidates("cylinder", (0.025, 0.12), (0.0, 0.0, 0.025), lying, PANDA))
    assert gs and all(abs(g.closing_axis[1]) == pytest.approx(1.0) for g in gs)
    assert all(g.width == pytest.approx(0.05) for g in gs)


def test_a_sphere_is_round_about_every_axis() -> None:
    gs = grasp_candidates("sphere", (0.025,), (0.0, 0.2, 0.025), UP, PANDA, rotation_steps=4)
    assert len(top(gs)) == 4 and len(side(gs)) == 4
    # The fingertips stay above the table.
    assert all(g.table_clearance >= 0.01 - 1e-12 for g in gs)


def test_a_flat_plate_has_no_top_grasp_the_fingertips_would_hit_the_table() -> None:
    gs = grasp_candidates("box", (0.06, 0.06, 0.01), (0.0, 0.0, 0.005), UP, PANDA,
                          approach="top")
    assert gs == []
    # Lifted 5 cm (on a stand, or held), it has.
    assert grasp_candidates("box", (0.06, 0.06, 0.01), (0.0, 0.0, 0.055), UP, PANDA,
                            approach="top")


def test_approach_choice_filters() -> None:
    args = ("box", (0.05, 0.05, 0.05), (0.0, 0.0, 0.025), UP, PANDA)
    assert {g.approach for g in grasp_candidates(*args, approach="top")} == {"top"}
    assert {g.approach for g in grasp_candidates(*args, approach="side")} == {"side"}
    with pytest.raises(ValueError, match="approach: expected 'auto', 'top' or 'side'"):
        grasp_candidates(*args, approach="below")  # type: ignore[arg-type]


def test_rank_prefers_the_reachable_and_cheap_and_is_deterministic() -> None:
    gs = grasp_candidates("cylinder", (0.025, 0.08), (0.1, 0.0, 0.04), UP, PANDA)

    def posture(g: Grasp) -> float | None:
        # A stand-in for Pa: side grasps that come from the -y side are out of reach, and
        # top grasps cost more the further their closing axis turns from world y.
        if g.approach == "side":
            return None if g.approach_axis[1] > 0.5 else 0.5
        return float(abs(g.closing_axis[0]))

    ranked = rank_grasps(gs, PANDA, 0.08, posture)
    assert ranked == sorted(ranked, key=lambda t: t[0])
    assert len(ranked) < len(gs)  # the unreachable ones are gone
    assert all(posture(g) is not None for _, g in ranked)
    assert ranked[0][1].approach == "top"
    again = rank_grasps(gs, PANDA, 0.08, posture)
    assert [id(g) for _, g in again] == [id(g) for _, g in ranked]


def test_bad_geometry_is_named() -> None:
    with pytest.raises(ValueError, match=r"GripperGeometry\.palm_depth: expected a length > 0 m"):
        GripperGeometry(0.0, 0.08, 0.0, 0.007, 0.02, 0.02)
    with pytest.raises(ValueError, match=r"GripperGeometry\.min_width"):
        GripperGeometry(0.09, 0.08, 0.04, 0.007, 0.02, 0.02)
    with pytest.raises(ValueError, match="shape: expected 'box', 'cylinder' or 'sphere'"):
        grasp_candidates("cone", (0.1,), (0, 0, 0), UP, PANDA)
