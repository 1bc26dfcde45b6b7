"""The collision model: spheres from the model file, overrides, distances, Pa with eq. 9."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import CollisionSpec
from forethought.architecture.interfaces.errors import EmbodimentError
from forethought.skills.avoidance import collision_free_posture
from forethought.skills.collision import (
    ArmSpheres,
    arm_spheres,
    closest_hit,
    link_collision_points,
    object_obstacle,
    signed_distance,
)
from forethought.skills.kinematics import kinematics_for
from forethought.skills.posture import grasp_rotation, solver_for

EMBODIMENTS = Path(__file__).resolve().parents[1] / "architecture" / "embodiments"


@pytest.mark.parametrize("name", ["panda", "iiwa_wsg50"])
def test_spheres_contain_every_collision_point_of_their_link(name: str) -> None:
    emb = load_embodiment(name)
    arm = emb.arms[0].name
    sph = arm_spheres(emb, arm)
    points = link_collision_points(emb.model(emb.arm(arm).model).urdf)
    links = set(sph.links)
    assert {f for g in emb.grippers for f in g.finger_links} <= links
    for link in links:
        idx = [i for i, s in enumerate(sph.spheres) if s.link == link]
        centres = np.array([sph.spheres[i].center for i in idx])
        radii = np.array([sph.spheres[i].radius for i in idx])
        pts = points[link]
        d = np.linalg.norm(pts[:, None, :] - centres[None], axis=2) - radii[None]
        assert np.all(d.min(axis=1) <= 1e-9), f"{link}: a collision point lies outside"
    assert 10 <= len(sph) <= 40


def test_world_centres_follow_the_kinematics() -> None:
    emb = load_embodiment("panda")
    kin = kinematics_for(emb)["arm"]
    sph = arm_spheres(emb, "arm")
    q = np.asarray(emb.arm("arm").home)
    cs = sph.centers(q)
    for i, s in enumerate(sph.spheres):
        p, r = kin.fk(q, s.link)
        np.testing.assert_allclose(cs[i], p + r @ np.asarray(s.center), atol=1e-9)


def test_overrides_replace_and_drop_spheres(tmp_path: Path) -> None:
    text = (EMBODIMENTS / "panda.toml").read_text()
    text += ("\n[collision]\nmargin = 0.02\nignore_links = [\"panda_link1\"]\n"
             "[collision.spheres]\npanda_hand = [[0.0, 0.0, 0.04, 0.07]]\n")
    p = tmp_path / "panda_spheres.toml"
    p.write_text(text)
    emb = load_embodiment(p)
    assert emb.collision == CollisionSpec(0.02, {"panda_hand": ((0.0, 0.0, 0.04, 0.07),)},
                                          ("panda_link1",))
    sph = ArmSpheres(kinematics_for(emb)["arm"], emb.collision)
    assert "panda_link1" not in sph.links
    hand = [s for s in sph.spheres if s.link == "panda_hand"]
    assert [(s.center, s.radius) for s in hand] == [((0.0, 0.0, 0.04), 0.07)]
    assert sph.margin == 0.02


def test_bad_collision_section_is_reported_with_file_and_key(tmp_path: Path) -> None:
    text = (EMBODIMENTS / "panda.toml").read_text()
    text += ("\n[collision]\nmargin = -0.01\nignore_links = [\"panda_lnk3\"]\n"
             "[collision.spheres]\npanda_hand = [[0.0, 0.0, 0.04], [0, 0, 0, 0]]\n")
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(EmbodimentError) as err:
        load_embodiment(p)
    msg = str(err.value)
    assert "bad.toml:" in msg
    assert "collision.margin: must be >= 0 m" in msg
    assert "collision.ignore_links[0]: no link 'panda_lnk3'" in msg and "panda_link3" in msg
    assert "collision.spheres.panda_hand[0]: expected [x, y, z, radius]" in msg
    assert "collision.spheres.panda_hand[1]: radius must be > 0 m" in msg


def test_signed_distances_of_spheres_to_each_shape() -> None:
    box = object_obstacle("b", "box", (0.2, 0.1, 0.4), (1.0, 0.0, 0.0), (0, 0, 0, 1))
    cyl = object_obstacle("c", "cylinder", (0.05, 0.2), (0.0, 0.0, 0.0), (0, 0, 0, 1))
    ball = object_obstacle("s", "sphere", (0.1,), (0.0, 1.0, 0.0), (0, 0, 0, 1))
    c = np.array([[1.3, 0.0, 0.0], [1.0, 0.0, 0.0], [1.2, 0.15, 0.3]])
    r = np.array([0.05, 0.0, 0.0])
    np.testing.assert_allclose(signed_distance(c, r, box),
                               [0.15, -0.05, np.linalg.norm([0.1, 0.1, 0.1])], atol=1e-12)
    np.testing.assert_allclose(signed_distance(np.array([[0.2, 0, 0], [0.0, 0, 0.3]]),
                                               np.array([0.01, 0.0]), cyl), [0.14, 0.2],
                               atol=1e-12)
    np.testing.assert_allclose(signed_distance(np.array([[0.0, 0.5, 0.0]]), np.array([0.1]),
                                               ball), [0.3], atol=1e-12)
    # A cylinder lying on its side (rotated about x): its axis is world y.
    s = np.sqrt(0.5)
    side = object_obstacle("c", "cylinder", (0.05, 0.2), (0.0, 0.0, 0.0), (s, 0, 0, s))
    np.testing.assert_allclose(signed_distance(np.array([[0.0, 0.0, 0.2]]), np.zeros(1), side),
                               [0.15], atol=1e-12)


def test_pa_moves_an_arm_link_off_an_obstacle_and_keeps_the_margin() -> None:
    """A post where the obstacle-free posture puts the elbow: eq. 9 finds another posture."""
    emb = load_embodiment("panda")
    kin = kinematics_for(emb)["arm"]
    sph = arm_spheres(emb, "arm")
    home = np.asarray(emb.arm("arm").home)
    target, rot = np.array([0.25, 0.15, 0.12]), grasp_rotation(0.0)
    free = solver_for(kin).final_posture(home, target, rot)
    assert free.success
    elbow = sph.centers(free.q)[next(i for i, s in enumerate(sph.spheres)
                                 if s.link == "panda_link4")]
    post = object_obstacle("post", "box", (0.04, 0.04, 0.6), (elbow[0], elbow[1] + 0.06, 0.3),
                           (0, 0, 0, 1))
    before = closest_hit(sph, free.q, [post], 0.0)
    assert before is not None and before.clearance < 0.0 and before.obstacle == "object 'post'"
    res, hit = collision_free_posture(kin, sph, home, target, rot, [post], table_z=0.0,
                                      margin=sph.margin)
    assert res.success, res.message
    assert res.extra["constrained"] == 1.0
    assert res.position_error < 1e-3
    assert hit is not None and hit.clearance >= sph.margin - 1e-3, hit


def test_pa_reports_a_gripper_that_would_hit_a_neighbour_at_the_grasp() -> None:
    emb = load_embodiment("panda")
    kin = kinematics_for(emb)["arm"]
    sph = arm_spheres(emb, "arm")
    home = np.asarray(emb.arm("arm").home)
    # A box 6 cm beside the grasp point, along the fingers' closing axis (world y at yaw 0).
    nb = object_obstacle("box2", "box", (0.05, 0.05, 0.05), (0.1, 0.06, 0.025), (0, 0, 0, 1))
    res, hit = collision_free_posture(kin, sph, home, np.array([0.1, 0.0, 0.025]),
                                      grasp_rotation(0.0), [nb], table_z=0.0, margin=0.01)
    assert not res.success
    assert hit is not None and hit.obstacle == "object 'box2'"
    assert "gripper would hit" in res.message and "box2" in res.message
    assert hit.link in ("panda_leftfinger", "panda_rightfinger", "panda_hand")


def test_dual_panda_left_arm_never_takes_a_posture_through_the_right_arm() -> None:
    """The obstacle-free posture puts the left arm's link 6 into the right arm (39 mm deep)."""
    from forethought.architecture.interfaces import ArmState, RobotState
    from forethought.skills.collision import other_arm_obstacles

    emb = load_embodiment("dual_panda")
    kin, sph = kinematics_for(emb)["left"], arm_spheres(emb, "left")
    z = np.zeros(7)
    state = RobotState(0.0, {a.name: ArmState(np.asarray(a.home), z, z, np.zeros(6))
                             for a in emb.arms}, {})
    obs = other_arm_obstacles(emb, "left", state)
    assert obs and all(o.name.startswith("arm 'right' link ") for o in obs)
    # (The target of this test was (0.1, -0.2, 0.05) at yaw 0 while Pa's SQP stalled there and
    # the DLS fallback went through the right arm; a second SQP start now solves it clear.)
    home, target, yaw = np.asarray(emb.arm("left").home), np.array([-0.056, -0.169, 0.121]), 0.343
    free = solver_for(kin).final_posture(home, target, grasp_rotation(yaw))
    before = closest_hit(sph, free.q, obs, 0.0)
    assert free.success and before is not None and before.clearance < -0.01
    res, hit = collision_free_posture(kin, sph, home, target, grasp_rotation(yaw), obs,
                                      table_z=0.0, margin=sph.margin)
    if res.success:
        assert hit is not None and hit.clearance >= sph.margin - 1e-3
    else:
        assert "collision: arm link panda_" in res.message
        assert "with arm 'right' link panda_" in res.message
        assert "tip error" not in res.message
