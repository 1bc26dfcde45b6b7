"""The embodiment loader: the shipped Panda, variants, and every kind of config error."""

from __future__ import annotations

import math
import re
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pybullet
import pybullet_data
import pytest

from forethought.architecture.configcheck import toml_key_lines
from forethought.architecture.embodiment import load_embodiment, shipped_embodiments
from forethought.architecture.embodiment_info import embodiment_summary
from forethought.architecture.interfaces import ControllerSpec, EmbodimentSpec
from forethought.architecture.interfaces.errors import EmbodimentError, InputError
from forethought.architecture.interfaces.geometry import quat_from_rpy
from forethought.architecture.urdf import CONTINUOUS_DEFAULT_RANGE

PANDA_TOML = Path(__file__).resolve().parent.parent / "architecture" / "embodiments" / "panda.toml"
PANDA_URDF = Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"


def panda_source() -> str:
    return PANDA_TOML.read_text(encoding="utf-8")


Replacement = tuple[str | re.Pattern[str], str]


def edited(*replacements: Replacement, extra: str = "") -> str:
    """The shipped Panda config with replacements (each must apply once) and text appended.

    A replacement is ``(old text, new text)`` or a ``(pattern, template)`` from
    :func:`assigned`.
    """
    text = panda_source()
    for old, new in replacements:
        if isinstance(old, re.Pattern):
            found = len(old.findall(text))
            assert found == 1, f"test setup: {old.pattern!r} matches {found} lines of panda.toml"
            text = old.sub(new, text, count=1)
        else:
            assert old in text, f"test setup: {old!r} not in panda.toml"
            text = text.replace(old, new, 1)
    if "[substitutions]" in extra:  # the test's own table stands in for the shipped one
        text, n = re.subn(r"\n\[substitutions\]\n.*?\n\]\n", "\n", text, count=1, flags=re.S)
        assert n == 1, "test setup: no [substitutions] table in panda.toml"
    return text + extra


def assigned(key: str, value: str) -> Replacement:
    """Give the one-line ``key = ...`` of panda.toml the TOML ``value``, whatever it was.

    Finds the key by name (not by its current value, which may be retuned); keeps
    the line's indentation and trailing comment.
    """
    pattern = re.compile(rf"^(?P<head>[ \t]*{re.escape(key)}[ \t]*=[ \t]*)[^#\n]*?(?=[ \t]*(#|$))",
                         re.MULTILINE)
    return pattern, r"\g<head>" + value.replace("\\", r"\\")


def write(tmp_path: Path, text: str, name: str = "robot.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def load_text(tmp_path: Path, text: str) -> EmbodimentSpec:
    return load_embodiment(write(tmp_path, text))


def errors_of(tmp_path: Path, text: str) -> list[str]:
    """Every diagnostic's message (without the FILE:LINE:COL prefix) of a config that fails."""
    with pytest.raises(EmbodimentError) as info:
        load_text(tmp_path, text)
    assert info.value.diagnostics, "an EmbodimentError carries its diagnostics"
    for d in info.value.diagnostics:
        assert d.file.endswith("robot.toml")
    return [d.message for d in info.value.diagnostics]


def has(messages: list[str], key_path: str, *fragments: str) -> bool:
    """Whether one message is about ``key_path`` and contains every fragment."""
    return any(m.startswith(f"{key_path}: ") and all(f in m for f in fragments)
               for m in messages)


# --------------------------------------------------------------------------- shipped panda


def test_shipped_panda_loads_with_limits_from_the_urdf() -> None:
    spec = load_embodiment("panda")
    assert spec.name == "panda"
    assert Path(spec.source) == PANDA_TOML
    (arm,) = spec.arms
    assert arm.joints == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert arm.tip_frame == "panda_grasptarget"
    assert arm.wrist_joint == "panda_hand_joint"
    # Straight from franka_panda/panda.urdf (the config does not narrow them).
    assert arm.lower == (-2.9671, -1.8326, -2.9671, -3.1416, -2.9671, -0.0873, -2.9671)
    assert arm.upper == (2.9671, 1.8326, 2.9671, 0.0, 2.9671, 3.8223, 2.9671)
    assert arm.velocity_limits == (2.175,) * 4 + (2.61,) * 3
    assert arm.effort_limits == (87.0,) * 4 + (12.0,) * 3
    assert arm.home == (0.0, -0.4, 0.0, -2.3, 0.0, 1.9, 0.785)
    (gripper,) = spec.grippers
    assert spec.gripper_of("arm") is gripper
    assert gripper.joints == ("panda_finger_joint1", "panda_finger_joint2")
    assert gripper.tactile_links == ("panda_leftfinger", "panda_rightfinger")
    assert (gripper.min_width, gripper.max_width, gripper.max_force) == (0.0, 0.08, 40.0)
    assert gripper.finger_friction == 1.5
    assert spec.capabilities == frozenset(
        {"arms:1", "arms>=1", "gripper:parallel", "tactile", "wrist_wrench"})
    assert dict(spec.roles) == {"primary": "arm"}
    assert dict(spec.skills) == {}  # no [skills] table: every skill runs by its own name
    assert spec.implementation("haptic_grasp") == "haptic_grasp"
    # One arm: a regrasp (handover between two hands) is put down and picked up again.
    assert dict(spec.substitutions) == {"regrasp": ("place", "release", "retreat", "reach",
                                                    "reach", "haptic_grasp", "lift")}
    (model,) = spec.models
    assert Path(model.urdf) == PANDA_URDF and Path(model.urdf).is_absolute()
    assert model.base_pose.position == (-0.45, 0.0, 0.0)
    assert model.base_pose.orientation == pytest.approx((0.0, 0.0, 0.0, 1.0))
    controller = tomllib.loads(panda_source())["controller"]
    assert spec.controller.physics_dt == controller["physics_dt"]
    assert spec.controller.control_substeps == controller["control_substeps"]
    assert spec.controller.max_joint_step == controller["max_joint_step"]
    assert spec.controller.control_dt == pytest.approx(
        controller["physics_dt"] * controller["control_substeps"])
    assert spec.workcell.table_size == (1.2, 0.9, 0.05)
    assert spec.noise.vision_position == 0.002


def test_a_bare_name_and_the_path_give_the_same_spec() -> None:
    assert shipped_embodiments()["panda"] == PANDA_TOML
    assert load_embodiment(PANDA_TOML) == load_embodiment("panda")
    assert load_embodiment(str(PANDA_TOML)) == load_embodiment("panda")


def test_unknown_shipped_name_suggests_the_closest() -> None:
    shipped = ", ".join(sorted(shipped_embodiments()))
    with pytest.raises(EmbodimentError, match=r"unknown embodiment 'pnada' \(did you mean "
                                              r"'panda'\?\); shipped: " + re.escape(shipped)):
        load_embodiment("pnada")


def test_summary_names_arms_grippers_roles_and_capabilities() -> None:
    text = embodiment_summary(load_embodiment("panda"))
    assert text.startswith("panda: One Franka Emika Panda")
    assert "arm arm: 7 joints of model panda" in text
    assert "gripper hand on arm: parallel" in text
    assert "fingers (tip frame): palm 39.0 mm behind the grasp point, tips 7.2 mm beyond it, " \
        "pads 46.3 mm long, 21.0 mm wide" in text
    assert "roles: primary -> arm" in text
    assert "capabilities: arms:1, arms>=1, gripper:parallel, tactile, wrist_wrench" in text


# --------------------------------------------------------------------------- variants


def test_variant_base_height_yaw_and_finger_friction(tmp_path: Path) -> None:
    text = edited(
        ("base_position = [-0.45, 0.0, 0.0]", "base_position = [-0.5, 0.1, 0.12]"),
        ("base_rpy = [0.0, 0.0, 0.0]", "base_rpy = [0.0, 0.0, 0.5]"),
        ("finger_friction = 1.5", "finger_friction = 2.25"),
        ('name = "panda"\n', 'name = "panda_raised"\n'),
    )
    spec = load_text(tmp_path, text)
    assert spec.name == "panda_raised"
    pose = spec.models[0].base_pose
    assert pose.position == (-0.5, 0.1, 0.12)
    assert pose.orientation == pytest.approx(pybullet.getQuaternionFromEuler([0.0, 0.0, 0.5]))
    assert spec.grippers[0].finger_friction == 2.25
    assert spec.source == str((tmp_path / "robot.toml").resolve())


def test_config_narrows_the_urdf_limits(tmp_path: Path) -> None:
    text = edited(("tip_frame = ", 'upper = [2.0, 1.5, 2.0, -0.1, 2.0, 3.5, 2.0]\n'
                                   "velocity_limits = [1.0, 1.0, 1.0, 1.0, 1.5, 1.5, 1.5]\n"
                                   "tip_frame = "))
    arm = load_text(tmp_path, text).arms[0]
    assert arm.upper == (2.0, 1.5, 2.0, -0.1, 2.0, 3.5, 2.0)
    assert arm.lower[3] == -3.1416  # not given: from the URDF
    assert arm.velocity_limits == (1.0,) * 4 + (1.5,) * 3
    assert arm.effort_limits == (87.0,) * 4 + (12.0,) * 3


def test_relative_model_path_resolves_against_the_config_folder(tmp_path: Path) -> None:
    (tmp_path / "models").mkdir()
    shutil.copy(PANDA_URDF, tmp_path / "models" / "my_panda.urdf")
    # The model's meshes go with it (the finger geometry is read from its collision meshes).
    shutil.copytree(PANDA_URDF.parent / "meshes" / "collision",
                    tmp_path / "models" / "meshes" / "collision")
    text = edited(('urdf = "pybullet_data:franka_panda/panda.urdf"',
                   'urdf = "models/my_panda.urdf"'))
    spec = load_text(tmp_path, text)
    assert spec.models[0].urdf == str((tmp_path / "models" / "my_panda.urdf").resolve())


def test_capabilities_follow_the_config(tmp_path: Path) -> None:
    no_extras = edited(('tactile_links = ["panda_leftfinger", "panda_rightfinger"]\n', ""),
                       ('wrist_joint = "panda_hand_joint"\n', ""))
    spec = load_text(tmp_path, no_extras)
    assert spec.capabilities == frozenset({"arms:1", "arms>=1", "gripper:parallel"})
    assert spec.arms[0].wrist_joint is None
    text = panda_source()
    start, end = text.index("[[grippers]]"), text.index("[sensors]")
    no_gripper = text[:start] + text[end:]
    assert load_text(tmp_path, no_gripper).capabilities == frozenset(
        {"arms:1", "arms>=1", "wrist_wrench"})


def test_substitutions_are_tuples_of_skill_names(tmp_path: Path) -> None:
    spec = load_text(tmp_path, edited(extra='\n[substitutions]\nregrasp = ["place", "reach", '
                                            '"haptic_grasp"]\n'))
    assert dict(spec.substitutions) == {"regrasp": ("place", "reach", "haptic_grasp")}
    assert "regrasp = place then reach then haptic_grasp" in embodiment_summary(spec)


def test_quat_from_rpy_matches_pybullet() -> None:
    rng = np.random.default_rng(7)
    for rpy in rng.uniform(-math.pi, math.pi, size=(20, 3)):
        q = quat_from_rpy(rpy)
        ref = pybullet.getQuaternionFromEuler(list(rpy))
        # q and -q are the same rotation
        assert min(np.abs(np.subtract(q, ref)).max(), np.abs(np.add(q, ref)).max()) < 1e-12


# --------------------------------------------------------------------------- file-level errors


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(EmbodimentError, match=r"nope\.toml: file not found"):
        load_embodiment(tmp_path / "nope.toml")


def test_toml_syntax_error_has_line_and_column(tmp_path: Path) -> None:
    with pytest.raises(EmbodimentError) as info:
        load_text(tmp_path, 'format = 1\nname = "x\n')
    (d,) = info.value.diagnostics
    assert d.line == 2 and d.col > 0
    assert d.message.startswith("invalid TOML")
    assert isinstance(info.value, InputError)


def test_format_version(tmp_path: Path) -> None:
    assert has(errors_of(tmp_path, edited(("format = 1\n", ""))), "format",
               "required key is missing")
    msgs = errors_of(tmp_path, edited(("format = 1\n", "format = 2\n")))
    assert msgs == ["format: unsupported format 2; this Forethought reads format = 1"]
    assert has(errors_of(tmp_path, edited(("format = 1\n", 'format = "1"\n'))), "format",
               "expected an integer, got a string")


def test_unknown_keys_at_every_level_suggest_the_closest(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(
        ('description = ', 'descripton = '),
        ("max_width = 0.08", "max_widht = 0.08\nmax_width = 0.08"),
        ("[controller]\n", "[controller]\ncontrol_steps = 3\n"),
        ('urdf = "pybullet', 'fixedbase = true\nurdf = "pybullet'),
    ))
    assert has(msgs, "descripton", "unknown key (did you mean 'description'?)")
    assert has(msgs, "grippers[0].max_widht", "did you mean 'max_width'?")
    assert has(msgs, "controller.control_steps", "did you mean 'control_substeps'?")
    assert has(msgs, "models[0].fixedbase", "did you mean 'fixed_base'?")
    msgs = errors_of(tmp_path, edited(extra="\n[workcell_extra]\nx = 1\n"))
    assert has(msgs, "workcell_extra", "unknown key")


def test_missing_required_keys(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(('tip_frame = "panda_grasptarget"\n', ""),
                                      ('type = "parallel"\n', "")))
    assert has(msgs, "arms[0].tip_frame", "required key is missing")
    assert has(msgs, "grippers[0].type", "required key is missing")
    text = panda_source()
    no_roles = text.replace('[roles]\nprimary = "arm"\n', "")
    assert has(errors_of(tmp_path, no_roles), "roles", "required key is missing")


def test_wrong_types_say_expected_and_actual(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(
        ("home = [0.0, -0.4, 0.0, -2.3, 0.0, 1.9, 0.785]", 'home = "ready"'),
        ("max_width = 0.08", 'max_width = "8 cm"'),
        assigned("control_substeps", "4.5"),
        ("base_rpy = [0.0, 0.0, 0.0]", 'base_rpy = [0.0, "up", 0.0]'),
        ('name = "panda"\n', "name = true\n"),
    ))
    assert has(msgs, "arms[0].home", "expected an array of 7 numbers, got a string ('ready')")
    assert has(msgs, "grippers[0].max_width", "expected a number, got a string ('8 cm')")
    assert has(msgs, "controller.control_substeps", "expected an integer, got a float (4.5)")
    assert has(msgs, "models[0].base_rpy[1]", "expected a number, got a string ('up')")
    assert has(msgs, "name", "expected a string, got a boolean (True)")
    msgs = errors_of(tmp_path, edited(('"panda_joint5",', "5,")))
    assert has(msgs, "arms[0].joints[4]", "expected a string, got an integer (5)")
    # An invalid joint list makes no spurious length error for home.
    assert not [m for m in msgs if m.startswith("arms[0].home")]


def test_units_and_ranges(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(
        assigned("physics_dt", "0.0"),
        assigned("min_width", "0.09"),
        assigned("max_force", "-1.0"),
        assigned("table_size", "[1.2, 0.9]"),
        assigned("force_std", "-0.1"),
        assigned("base_position", "[-0.45, inf, 0.0]"),
        assigned("home", "[0.0, -0.4, 0.0, 0.5, 0.0, 1.9, 0.785]"),
    ))
    assert has(msgs, "controller.physics_dt", "must be > 0 s, got 0 s")
    assert has(msgs, "grippers[0].min_width", "must be less than max_width")
    assert has(msgs, "grippers[0].max_force", "must be > 0 N, got -1 N")
    assert has(msgs, "workcell.table_size", "expected 3 values (x, y, z extents in m), got 2")
    assert has(msgs, "sensors.force_std", "must be >= 0 N")
    assert has(msgs, "models[0].base_position[1]", "must be finite")
    assert has(msgs, "arms[0].home[3]", "0.5 rad is outside the limits of 'panda_joint4' "
                                        "[-3.1416, 0] rad")


def test_rate_margin_defaults_and_must_be_at_least_one(tmp_path: Path) -> None:
    assert "rate_margin" not in tomllib.loads(panda_source())["controller"]
    assert load_embodiment("panda").controller.rate_margin == ControllerSpec().rate_margin
    wider = load_text(tmp_path, edited(("[controller]\n", "[controller]\nrate_margin = 2\n")))
    assert wider.controller.rate_margin == 2.0
    msgs = errors_of(tmp_path, edited(("[controller]\n", "[controller]\nrate_margin = 0.9\n")))
    assert has(msgs, "controller.rate_margin", "must be >= 1, got 0.9")


def test_list_lengths_follow_the_joints(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(("home = [0.0, -0.4, 0.0, -2.3, 0.0, 1.9, 0.785]",
                                       "home = [0.0, -0.4, 0.0, -2.3, 0.0, 1.9]\n"
                                       "lower = [-1.0, -1.0]")))
    assert has(msgs, "arms[0].home", "expected 7 values (one per joint of arms[0].joints), got 6")
    assert has(msgs, "arms[0].lower", "expected 7 values")


def test_every_error_is_reported_at_once_with_lines(tmp_path: Path) -> None:
    text = edited(("panda_joint4", "panda_joint9"),
                  ("max_speed = 0.1", "max_speed = 0"),
                  ('primary = "arm"', 'primary = "arms"'))
    with pytest.raises(EmbodimentError) as info:
        load_text(tmp_path, text)
    diags = info.value.diagnostics
    assert len(diags) == 3
    lines = text.splitlines()
    by_path = {d.message.split(":")[0]: d for d in diags}
    assert "panda_joint9" in lines[by_path["arms[0].joints[3]"].line - 1]
    assert lines[by_path["grippers[0].max_speed"].line - 1].startswith("max_speed = 0")
    assert lines[by_path["roles.primary"].line - 1].startswith("primary")
    # The exception's text has one line per problem, each FILE:LINE:COL: key.path: message.
    text_lines = str(info.value).splitlines()
    assert len(text_lines) == 3
    assert all(t.split(":")[0].endswith("robot.toml") for t in text_lines)


# --------------------------------------------------------------------------- model file checks


def test_model_file_that_does_not_exist(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(('urdf = "pybullet_data:franka_panda/panda.urdf"',
                                       'urdf = "robots/missing.urdf"')))
    assert has(msgs, "models[0].urdf", "model file 'robots/missing.urdf' does not exist",
               str(tmp_path / "robots" / "missing.urdf"))
    msgs = errors_of(tmp_path, edited(('urdf = "pybullet_data:franka_panda/panda.urdf"',
                                       'urdf = "pybullet_data:franka_panda/nothing.urdf"')))
    assert has(msgs, "models[0].urdf", "does not exist")


def test_model_file_must_be_a_safe_urdf(tmp_path: Path) -> None:
    (tmp_path / "dtd.urdf").write_text(
        '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x "y">]>\n<robot name="r"/>\n')
    msgs = errors_of(tmp_path, edited(('urdf = "pybullet_data:franka_panda/panda.urdf"',
                                       'urdf = "dtd.urdf"')))
    assert has(msgs, "models[0].urdf", "refuses DTDs")
    (tmp_path / "broken.urdf").write_text("<robot name='r'><link name='a'></robot>")
    msgs = errors_of(tmp_path, edited(('urdf = "pybullet_data:franka_panda/panda.urdf"',
                                       'urdf = "broken.urdf"')))
    assert has(msgs, "models[0].urdf", "not well-formed XML")
    msgs = errors_of(tmp_path, edited(('urdf = "pybullet_data:franka_panda/panda.urdf"',
                                       'urdf = "pybullet_data:plane.obj"')))
    assert has(msgs, "models[0].urdf", "only URDF model files")


def test_joints_and_links_the_urdf_does_not_have(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(
        ('"panda_joint4"', '"panda_joint9"'),
        ('tip_frame = "panda_grasptarget"', 'tip_frame = "panda_grasp_target"'),
        ('wrist_joint = "panda_hand_joint"', 'wrist_joint = "panda_hand_jiont"'),
        ('joints = ["panda_finger_joint1", "panda_finger_joint2"]',
         'joints = ["panda_finger_joint1", "panda_finger_joint3"]'),
        ('finger_links = ["panda_leftfinger", "panda_rightfinger"]',
         'finger_links = ["panda_leftfinger", "panda_rigthfinger"]'),
    ))
    assert has(msgs, "arms[0].joints[3]", "joint 'panda_joint9' is not in "
                                          "franka_panda/panda.urdf (did you mean 'panda_joint4'?)")
    assert has(msgs, "arms[0].tip_frame", "did you mean 'panda_grasptarget'?")
    assert has(msgs, "arms[0].wrist_joint", "did you mean 'panda_hand_joint'?")
    assert has(msgs, "grippers[0].joints[1]", "joint 'panda_finger_joint3' is not in")
    assert has(msgs, "grippers[0].finger_links[1]", "did you mean 'panda_rightfinger'?")


def test_tactile_links_must_be_finger_links(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(
        ('tactile_links = ["panda_leftfinger", "panda_rightfinger"]',
         'tactile_links = ["panda_leftfinger", "panda_hand"]')))
    assert has(msgs, "grippers[0].tactile_links[1]", "'panda_hand' is not one of "
                                                     "grippers[0].finger_links")


def test_arm_joints_must_move_and_form_a_chain_in_order(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(('"panda_joint7"]', '"panda_joint8"]')))
    assert has(msgs, "arms[0].joints[6]", "joint 'panda_joint8' is fixed")
    msgs = errors_of(tmp_path, edited(('"panda_joint2", "panda_joint3"',
                                       '"panda_joint3", "panda_joint2"')))
    assert has(msgs, "arms[0].joints[2]", "'panda_joint2' does not follow 'panda_joint3'")
    msgs = errors_of(tmp_path, edited(('tip_frame = "panda_grasptarget"',
                                       'tip_frame = "panda_link3"')))
    assert has(msgs, "arms[0].tip_frame", "not below the arm's last joint 'panda_joint7'")
    msgs = errors_of(tmp_path, edited(('joints = ["panda_finger_joint1", "panda_finger_joint2"]',
                                       'joints = ["panda_finger_joint1", "panda_joint7"]')))
    assert has(msgs, "grippers[0].joints[1]", "is one of arm 'arm''s joints")


def test_config_limits_may_only_narrow_the_urdf(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(("tip_frame = ", (
        "lower = [-3.0, -1.8, -2.9, -3.1, -2.9, -0.08, -2.9]\n"
        "upper = [2.9, 1.8, 2.9, -3.2, 2.9, 3.9, 2.9]\n"
        "velocity_limits = [3.0, 2.0, 2.0, 2.0, 2.0, 2.0, 0.0]\n"
        "tip_frame = "))))
    assert has(msgs, "arms[0].lower[0]", "-3 rad is below the lower limit of 'panda_joint1'",
               "(-2.9671 rad)", "may only narrow")
    assert has(msgs, "arms[0].upper[5]", "3.9 rad is above the upper limit of 'panda_joint6'")
    assert has(msgs, "arms[0].lower[3]", "inconsistent limits of 'panda_joint4': lower -3.1 >= "
                                         "upper -3.2 rad")
    assert has(msgs, "arms[0].velocity_limits[0]", "3 rad/s is above the velocity limit")
    assert has(msgs, "arms[0].velocity_limits[6]", "must be > 0 rad/s")


def test_roles_and_grippers_must_name_declared_arms(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(('primary = "arm"', 'primary = "arm"\nsecondary = "left"'),
                                      ('arm = "arm"\ntype', 'arm = "amr"\ntype')))
    assert has(msgs, "roles.secondary", "arm 'left' is not declared in [[arms]]")
    assert has(msgs, "grippers[0].arm", "arm 'amr' is not declared in [[arms]] "
                                        "(did you mean 'arm'?)")
    empty_roles = edited(('[roles]\nprimary = "arm"\n', "[roles]\n"))
    assert has(errors_of(tmp_path, empty_roles), "roles", "declare at least one hand role")


def test_an_arm_carries_at_most_one_gripper(tmp_path: Path) -> None:
    text = panda_source()
    gripper = text[text.index("[[grippers]]"):text.index("[sensors]")]
    twice = text.replace(gripper, gripper + gripper.replace('name = "hand"', 'name = "hand2"'))
    assert has(errors_of(tmp_path, twice), "grippers[1].arm", "arm 'arm' already has a gripper "
                                                              "(grippers[0])")


def test_duplicate_names(tmp_path: Path) -> None:
    text = panda_source()
    arm = text[text.index("[[arms]]"):text.index("[[grippers]]")]
    msgs = errors_of(tmp_path, text.replace(arm, arm + arm))
    assert has(msgs, "arms[1].name", "arm 'arm' is already declared at arms[0]")


def test_skills_and_substitutions_values(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, edited(extra='\n[skills]\nlift = 3\nplace = "plaec"\n'
                                            '\n[substitutions]\nregrasp = "place"\n'))
    assert has(msgs, "skills.lift", "expected a string, got an integer (3)")
    assert has(msgs, "skills.place", "'plaec' is not a registered skill (did you mean 'place'?); "
                                     "registered: bimanual_grasp, bimanual_lift, bimanual_place, "
                                     "bimanual_transport, haptic_grasp, "
                                     "lift, place, reach, regrasp, release, retreat")
    assert has(msgs, "substitutions.regrasp", "expected an array of strings")


def test_skills_table_lists_only_what_differs(tmp_path: Path) -> None:
    spec = load_text(tmp_path, edited(extra='\n[skills]\nretreat = "lift"\n'))
    assert dict(spec.skills) == {"retreat": "lift"}
    assert spec.implementation("retreat") == "lift"
    assert spec.implementation("reach") == "reach"


# --------------------------------------------------------------------------- own URDF

_TOY_URDF = """<?xml version="1.0"?>
<robot name="toy">
  <link name="base"/><link name="l1"/>
  <link name="l2"><inertial><mass value="0.5"/></inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.04 0.1 0.02"/></geometry></collision>
  </link>
  <link name="tip"><inertial><mass value="0.01"/></inertial></link>
  <link name="fl"><inertial><mass value="0.05"/></inertial>
    <collision><origin xyz="0 0.005 0.025"/><geometry><box size="0.02 0.01 0.05"/></geometry>
    </collision></link>
  <link name="fr"><inertial><mass value="0.05"/></inertial>
    <collision><origin xyz="0 -0.005 0.025"/><geometry><box size="0.02 0.01 0.05"/></geometry>
    </collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <limit lower="{lo}" upper="{hi}" velocity="{vel}" effort="10"/></joint>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/>
    <limit velocity="2" effort="5"/></joint>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="0 0 0.1"/></joint>
  <joint name="f1" type="prismatic"><parent link="l2"/><child link="fl"/>
    <origin xyz="0 0 0.06"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.03" velocity="0.1" effort="20"/></joint>
  <joint name="f2" type="prismatic"><parent link="l2"/><child link="fr"/>
    <origin xyz="0 0 0.06"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.03" velocity="0.1" effort="20"/></joint>
  <transmission name="t"><joint name="not_a_real_joint"/></transmission>
</robot>
"""

_TOY_TOML = """format = 1
name = "toy"
[[models]]
name = "toy"
urdf = "toy.urdf"
[[arms]]
name = "a"
model = "toy"
joints = ["j1", "j2"]
tip_frame = "tip"
wrist_joint = "tool"
home = [0.0, 0.0]
{arm_extra}
[[grippers]]
name = "g"
arm = "a"
type = "parallel"
joints = ["f1", "f2"]
finger_links = ["fl", "fr"]
max_width = 0.06
min_width = 0.0
max_force = 10.0
max_speed = 0.05
[roles]
left = "a"
[skills]
reach = "reach"
"""


def toy(tmp_path: Path, lo: str = "-1", hi: str = "1", vel: str = "1.5",
        arm_extra: str = "") -> str:
    (tmp_path / "toy.urdf").write_text(_TOY_URDF.format(lo=lo, hi=hi, vel=vel))
    return _TOY_TOML.format(arm_extra=arm_extra)


def test_own_robot_with_continuous_joint_and_defaults(tmp_path: Path) -> None:
    spec = load_text(tmp_path, toy(tmp_path))
    arm = spec.arm("a")
    assert arm.lower == (-1.0, -CONTINUOUS_DEFAULT_RANGE)
    assert arm.upper == (1.0, CONTINUOUS_DEFAULT_RANGE)
    assert arm.velocity_limits == (1.5, 2.0)
    assert spec.grippers[0].finger_friction == 1.0  # default
    assert spec.grippers[0].tactile_links == ()
    assert spec.capabilities == frozenset({"arms:1", "arms>=1", "gripper:parallel",
                                           "wrist_wrench"})
    assert spec.controller.control_substeps == 4  # defaults when [controller] is absent
    assert dict(spec.roles) == {"left": "a"}
    # A continuous joint may be narrowed to anything, even beyond +-2 pi.
    wide = load_text(tmp_path, toy(tmp_path, arm_extra="lower = [-1.0, -10.0]"))
    assert wide.arm("a").lower == (-1.0, -10.0)


def test_inconsistent_or_missing_limits_in_the_urdf(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, toy(tmp_path, lo="0.5", hi="0.5"))
    assert has(msgs, "arms[0].joints[0]", "inconsistent limits of 'j1' in",
               "/toy.urdf:",
               "lower 0.5 >= upper 0.5 rad")
    msgs = errors_of(tmp_path, toy(tmp_path, vel="0"))
    assert has(msgs, "arms[0].joints[0]", "joint 'j1' has no velocity limit in",
               "give it in arms[0].velocity_limits")
    fixed = load_text(tmp_path, toy(tmp_path, vel="0", arm_extra="velocity_limits = [1.0, 2.0]"))
    assert fixed.arm("a").velocity_limits == (1.0, 2.0)


def test_transmission_joints_are_not_model_joints(tmp_path: Path) -> None:
    text = toy(tmp_path).replace('joints = ["j1", "j2"]', 'joints = ["j1", "not_a_real_joint"]')
    assert has(errors_of(tmp_path, text), "arms[0].joints[1]",
               "joint 'not_a_real_joint' is not in")


# --------------------------------------------------------------------------- key lines


def test_toml_key_lines_follow_tables_arrays_and_multiline_values() -> None:
    src = (
        "format = 1\n"              # 1
        "[[arms]]\n"                # 2
        "name = 'a'\n"              # 3
        "joints = [\"x\",\n"        # 4
        "  \"y\"]  # ] not here\n"  # 5
        "home = [0, 0]\n"           # 6
        "[[arms]]\n"                # 7
        "  name = \"b\"\n"          # 8
        "[workcell]\n"              # 9
        "table.size = [1, 2, 3]\n"  # 10
    )
    lines = toml_key_lines(src)
    assert lines["format"] == (1, 1)
    assert lines["arms[0]"] == (2, 1)
    assert lines["arms[0].joints"] == (4, 1)
    assert lines["arms[0].home"] == (6, 1)
    assert lines["arms[1].name"] == (8, 3)
    assert lines["workcell.table.size"] == (10, 1)
