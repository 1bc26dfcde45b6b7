"""The gripper contract (docs/embodiments.md): checked at load, each violation at its key.

The shipped Panda and iiwa/WSG-50 satisfy it and get their finger geometry from
their collision shapes; a broken variant of the Panda's model file (copied with
its meshes and edited) shows each check.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from test_embodiment import PANDA_URDF, assigned, edited, errors_of, has, load_text

from forethought.architecture.embodiment import load_embodiment


def test_shipped_grippers_get_their_geometry_from_the_model() -> None:
    panda = load_embodiment("panda").grippers[0]
    # panda.urdf: grasp target 105 mm from the hand frame; hand mesh up to 66.0 mm; fingers
    # from 58.4 mm (joint origin) to 58.4 + 53.8 mm (finger mesh), 21 mm wide.
    assert panda.palm_depth == pytest.approx(0.105 - 0.0659622, abs=1e-6)
    assert panda.finger_reach == pytest.approx(0.0584 + 0.053849 - 0.105, abs=1e-6)
    assert panda.pad_length == pytest.approx(panda.finger_reach + panda.palm_depth, abs=1e-6)
    assert panda.finger_width == pytest.approx(2 * 0.0104948, abs=1e-6)
    wsg = load_embodiment("iiwa_wsg50").grippers[0]
    # iiwa_wsg50.urdf: housing to 72.5 mm, grasp target at 127.5 mm, jaws 65 mm long, 20 mm wide.
    assert wsg.palm_depth == pytest.approx(0.055, abs=1e-6)
    assert wsg.finger_reach == pytest.approx(0.010, abs=1e-6)
    assert wsg.pad_length == pytest.approx(0.065, abs=1e-6)
    assert wsg.finger_width == pytest.approx(0.020, abs=1e-6)


def test_the_config_overrides_the_derived_geometry(tmp_path: Path) -> None:
    spec = load_text(tmp_path, edited().replace(
        "finger_friction = 1.5", "finger_friction = 1.5\npalm_depth = 0.05\npad_length = 0.03"))
    g = spec.grippers[0]
    assert (g.palm_depth, g.pad_length) == (0.05, 0.03)
    assert g.finger_reach == pytest.approx(0.007249, abs=1e-6)  # still derived
    msgs = errors_of(tmp_path, edited().replace("finger_friction = 1.5",
                                                "finger_friction = 1.5\npalm_depth = -0.01"))
    assert has(msgs, "grippers[0].palm_depth", "must be > 0 m")


def broken_panda(tmp_path: Path, old: str, new: str) -> str:
    """The Panda config on a copy of panda.urdf (with its meshes) where ``old`` becomes ``new``."""
    text = PANDA_URDF.read_text(encoding="utf-8")
    assert old in text, f"test setup: {old!r} not in panda.urdf"
    (tmp_path / "m").mkdir(exist_ok=True)
    (tmp_path / "m" / "panda.urdf").write_text(text.replace(old, new, 1), encoding="utf-8")
    if not (tmp_path / "m" / "meshes").exists():
        shutil.copytree(PANDA_URDF.parent / "meshes" / "collision",
                        tmp_path / "m" / "meshes" / "collision")
    return edited(('urdf = "pybullet_data:franka_panda/panda.urdf"', 'urdf = "m/panda.urdf"'))


FINGER1 = '<joint name="panda_finger_joint1" type="prismatic">'


@pytest.mark.parametrize(("old", "new", "key", "fragment"), [
    (FINGER1, FINGER1.replace("prismatic", "revolute"), "grippers[0].joints[0]",
     "finger joints must be prismatic"),
    ('<limit effort="20" lower="0.0" upper="0.04"', '<limit effort="20" lower="-0.01" '
     'upper="0.04"', "grippers[0].joints[0]", "a finger joint is 0 when closed"),
    ('<axis xyz="0 1 0"/>\n    <limit effort="20"', '<axis xyz="1 0 0"/>\n    <limit effort="20"',
     "grippers[0].joints[0]", "the fingers must close along the tip frame's y axis"),
    ('<axis xyz="0 1 0"/>\n    <limit effort="20"', '<axis xyz="0 -1 0"/>\n    <limit effort="20"',
     "grippers[0].joints[0]", "moves its finger toward the other one"),
    ('<origin rpy="0 0 0" xyz="0 0 0.0584"/>', '<origin rpy="0 0 0" xyz="0 0.01 0.0584"/>',
     "grippers[0].joints", "mm apart in m/panda.urdf; a finger joint must be 0"),
    ('<origin rpy="0 0 0" xyz="0 0.01 0.02"/>\n       <mass value="0.1"/>',
     '<origin rpy="0 0 0" xyz="0 0.01 0.02"/>\n       <mass value="0.0"/>',
     "grippers[0].finger_links[0]", "has no mass"),
    ('<origin rpy="0 0 0" xyz="0 0 0.105"/>', '<origin rpy="3.14159265 0 0" xyz="0 0 0.105"/>',
     "arms[0].tip_frame", "its z axis must point out of the gripper"),
    ('<origin rpy="0 0 0" xyz="0 0 0.105"/>', '<origin rpy="0 0 1.5707963" xyz="0 0 0.105"/>',
     "grippers[0].joints[0]", "the fingers must close along the tip frame's y axis"),
    ('<origin rpy="0 0 0" xyz="0 0 0.105"/>', '<origin rpy="0 0 0" xyz="0 0 0.2"/>',
     "arms[0].tip_frame", "it must be the grasp point between the finger pads"),
    ('<mesh filename="package://meshes/collision/finger.obj"/>',
     '<mesh filename="package://meshes/collision/no_such_finger.obj"/>',
     "grippers[0]", "no_such_finger.obj' not found"),
])
def test_each_broken_model_is_reported_at_its_key(tmp_path: Path, old: str, new: str, key: str,
                                                  fragment: str) -> None:
    msgs = errors_of(tmp_path, broken_panda(tmp_path, old, new))
    assert has(msgs, key, fragment), msgs


def test_a_width_the_fingers_cannot_open_to(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(assigned("max_width", "0.09")))
    assert has(msgs, "grippers[0].max_width", "wider than the fingers open",
               "0.04 + 0.04 = 0.08 m")


def test_one_finger_joint_or_links_out_of_order(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(
        ('joints = ["panda_finger_joint1", "panda_finger_joint2"]',
         'joints = ["panda_finger_joint1"]')))
    assert has(msgs, "grippers[0].joints", "two finger joints")
    msgs = errors_of(tmp_path, edited(assigned("finger_links",
                                               '["panda_rightfinger", "panda_leftfinger"]')))
    assert has(msgs, "grippers[0].finger_links[0]", "does not move with finger joint")


def test_a_wrist_sensor_that_carries_no_mass_has_no_tare(tmp_path: Path) -> None:
    # The grasp target's joint carries only the massless grasp-target link.
    msgs = errors_of(tmp_path, edited(assigned("wrist_joint", '"panda_grasptarget_hand"')))
    assert has(msgs, "arms[0].wrist_joint", "have no mass", "tare")
