"""Load and validate an embodiment config: one TOML file per robot (DESIGN.md, "Embodiments").

A new robot is a new config file plus its model file (URDF), never a code
change; ``docs/embodiments.md`` describes every key. :func:`load_embodiment`
checks the whole file and raises one :class:`EmbodimentError` that lists every
problem, each as ``FILE[:LINE:COL]: key.path: message``, for example::

    panda.toml:18:1: arms[0].joints[3]: joint 'panda_joint9' is not in
    franka_panda/panda.urdf (did you mean 'panda_joint4'?)

Joint limits come from the model file; the config may only narrow them.

Model files are read by :mod:`architecture.urdf`; derived capabilities, the
summary and role remapping live in :mod:`architecture.embodiment_info`.

The generic TOML checking (:class:`ConfigChecker`, :func:`read_toml`,
:func:`resolve_config`) is shared with :mod:`architecture.scenario`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from forethought.architecture.collision_config import read_collision
from forethought.architecture.configcheck import (
    ConfigChecker,
    fmt_number,
    join_path,
    read_toml,
    resolve_config,
)
from forethought.architecture.embodiment_info import derive_capabilities
from forethought.architecture.gripper_model import (
    GEOMETRY_KEYS,
    FingerGeometry,
    GripperContext,
    check_gripper,
)
from forethought.architecture.interfaces import (
    ArmSpec,
    ControllerSpec,
    EmbodimentSpec,
    GripperSpec,
    ModelSpec,
    Pose,
    SensorNoise,
    WorkcellSpec,
)
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.architecture.interfaces.geometry import quat_from_rpy
from forethought.architecture.urdf import (
    UrdfJoint,
    UrdfModel,
    file_limits,
    read_urdf,
    resolve_model_path,
    urdf_label,
)
from forethought.skills import registry

FORMAT_VERSION = 1
EMBODIMENTS_DIR = Path(__file__).resolve().parent / "embodiments"
GRIPPER_TYPES = ("parallel",)

__all__ = [
    "EMBODIMENTS_DIR",
    "FORMAT_VERSION",
    "GRIPPER_TYPES",
    "check_format",
    "load_embodiment",
    "shipped_embodiments",
]


def shipped_embodiments() -> dict[str, Path]:
    """Name -> path of every embodiment shipped in ``architecture/embodiments/``."""
    return {p.stem: p for p in sorted(EMBODIMENTS_DIR.glob("*.toml"))}


def load_embodiment(name_or_path: str | Path) -> EmbodimentSpec:
    """Load, check and derive an :class:`EmbodimentSpec`.

    ``name_or_path`` is a shipped name (``"panda"``: a string without ``/`` and
    without the ``.toml`` suffix) or the path of a TOML file. Raises
    :class:`EmbodimentError` listing every problem found.
    """
    path, shown = resolve_config(name_or_path, shipped_embodiments(), "embodiment")
    source, data = read_toml(path, shown)
    check = ConfigChecker(shown, source)
    spec = _EmbodimentReader(check, path.resolve()).read(data)
    check.raise_if_errors()
    assert spec is not None  # no diagnostics means every part was read
    return spec


def check_format(check: ConfigChecker, data: Mapping[str, Any]) -> bool:
    """Check the ``format`` key; ``False`` if the file is of a format this code cannot read."""
    fmt = check.integer(data, "format", "")
    if fmt is not None and fmt != FORMAT_VERSION:
        check.error("format", f"unsupported format {fmt}; this Forethought reads "
                              f"format = {FORMAT_VERSION}")
        return False
    return True


_TOP_KEYS = ("format", "name", "description", "models", "arms", "grippers", "sensors",
             "roles", "skills", "substitutions", "controller", "workcell", "collision")
_MODEL_KEYS = ("name", "urdf", "base_position", "base_rpy", "fixed_base")
_ARM_KEYS = ("name", "model", "joints", "tip_frame", "wrist_joint", "home", "lower", "upper",
             "velocity_limits", "effort_limits")
_LIMIT_KEYS = ("lower", "upper", "velocity_limits", "effort_limits")
_GRIPPER_KEYS = ("name", "arm", "type", "joints", "finger_links", "tactile_links", "max_width",
                 "min_width", "max_force", "max_speed", "finger_friction", *GEOMETRY_KEYS)
_SENSOR_KEYS = ("vision_position_std", "force_std", "joint_position_std")
_CONTROLLER_KEYS = ("physics_dt", "control_substeps", "position_gain", "velocity_gain",
                    "max_joint_step", "rate_margin")
_WORKCELL_KEYS = ("table_size", "table_center", "table_friction")


@dataclass
class _ArmNames:
    """What grippers need of an arm even when the arm itself has errors."""

    urdf: UrdfModel | None = None
    joints: tuple[str, ...] | None = None  # set once they are known to be in the model
    path: str = ""  # e.g. "arms[0]"
    tip: str | None = None  # set once the tip frame is known to be in the model
    wrist: str | None = None


class _EmbodimentReader:
    """Reads one embodiment, section by section, into ``check``'s diagnostics.

    Each section method returns ``None`` when it found a problem; :meth:`read`
    returns a spec only when there were none.
    """

    def __init__(self, check: ConfigChecker, path: Path) -> None:
        self.check = check
        self.path = path
        self.urdfs: dict[str, UrdfModel | None] = {}  # model name -> parsed file
        self.arm_names: dict[str, _ArmNames] = {}  # every declared arm, valid or not

    def read(self, data: Mapping[str, Any]) -> EmbodimentSpec | None:
        c = self.check
        if not check_format(c, data):
            return None
        c.unknown_keys(data, "", _TOP_KEYS)
        name = c.string(data, "name", "")
        description = c.string(data, "description", "", default="", nonempty=False)
        models = self.models(data)
        arms = self.arms(data)
        grippers = self.grippers(data, arms)
        roles = self.str_table(data, "roles")
        skills = self.str_table(data, "skills")
        substitutions = self.substitutions(data)
        noise = self.sensors(data)
        controller = self.controller(data)
        workcell = self.workcell(data)
        collision = read_collision(c, data, self.model_links())
        if collision is None:
            return None
        if c.diagnostics or name is None or description is None or models is None \
                or arms is None or grippers is None or roles is None or skills is None \
                or substitutions is None or noise is None or controller is None \
                or workcell is None:
            return None
        arm_specs = tuple(arms.values())
        return EmbodimentSpec(
            name=name, source=str(self.path), models=models, arms=arm_specs,
            grippers=grippers, roles=roles, skills=skills,
            capabilities=derive_capabilities(arm_specs, grippers),
            controller=controller, workcell=workcell, substitutions=substitutions,
            substitution_params=self.substitution_params, noise=noise,
            description=description, collision=collision)

    def model_links(self) -> frozenset[str] | None:
        """Links of every parsed model file (None if one failed to parse)."""
        if any(u is None for u in self.urdfs.values()):
            return None
        return frozenset().union(*(u.links for u in self.urdfs.values() if u is not None))

    # ------------------------------------------------------------------ models
    def models(self, data: Mapping[str, Any]) -> tuple[ModelSpec, ...] | None:
        c = self.check
        out: list[ModelSpec] = []
        ok = True
        seen: dict[str, str] = {}
        for p, m in c.tables(data, "models", "", required=True):
            c.unknown_keys(m, p, _MODEL_KEYS)
            name = c.string(m, "name", p)
            c.unique_name(name, p, seen, "model")
            urdf = c.string(m, "urdf", p)
            position = c.numbers(m, "base_position", p, (0.0, 0.0, 0.0), length=3,
                                 what="x, y, z in m", unit="m")
            rpy = c.numbers(m, "base_rpy", p, (0.0, 0.0, 0.0), length=3,
                            what="roll, pitch, yaw in rad", unit="rad")
            fixed = c.boolean(m, "fixed_base", p, True)
            model_path = self.model_file(urdf, f"{p}.urdf") if urdf is not None else None
            if name is not None and name not in self.urdfs:
                parsed = self.parse_model(model_path, f"{p}.urdf") if model_path else None
                self.urdfs[name] = parsed
            if name is None or model_path is None or position is None or rpy is None \
                    or fixed is None:
                ok = False
                continue
            pose = Pose((position[0], position[1], position[2]), quat_from_rpy(rpy))
            out.append(ModelSpec(name, str(model_path), pose, fixed))
        return tuple(out) if ok and out else None

    def model_file(self, urdf: str, path: str) -> Path | None:
        resolved = resolve_model_path(urdf, self.path.parent)
        if resolved.suffix.lower() != ".urdf":
            self.check.error(path, f"'{urdf}': only URDF model files (.urdf) are supported")
            return None
        if not resolved.is_file():
            self.check.error(path, f"model file '{urdf}' does not exist (looked at {resolved})")
            return None
        return resolved

    def parse_model(self, model_path: Path, path: str) -> UrdfModel | None:
        try:
            return read_urdf(model_path)
        except (ValueError, OSError) as exc:
            self.check.error(path, f"{model_path.name}: {exc}")
            return None

    def model_of(self, model: str | None, path: str) -> UrdfModel | None:
        """The parsed file of a declared model name; report an unknown name."""
        if model is None:
            return None
        if model not in self.urdfs:
            self.check.error(path, f"model '{model}' is not declared in [[models]]"
                                   f"{did_you_mean(model, self.urdfs)}")
            return None
        return self.urdfs[model]

    # ------------------------------------------------------------------ arms
    def arms(self, data: Mapping[str, Any]) -> dict[str, ArmSpec] | None:
        c = self.check
        out: dict[str, ArmSpec] = {}
        ok = True
        seen: dict[str, str] = {}
        for p, a in c.tables(data, "arms", "", required=True):
            c.unknown_keys(a, p, _ARM_KEYS)
            name = c.string(a, "name", p)
            c.unique_name(name, p, seen, "arm")
            names = _ArmNames(path=p)
            if name is not None:
                self.arm_names.setdefault(name, names)
            arm = self.arm(a, p, name, names)
            if arm is None:
                ok = False
            else:
                out[arm.name] = arm
        return out if ok and out else None

    def arm(self, a: Mapping[str, Any], p: str, name: str | None,
            names: _ArmNames) -> ArmSpec | None:
        c = self.check
        model = c.string(a, "model", p)
        joints = c.strings(a, "joints", p)
        tip = c.string(a, "tip_frame", p)
        wrist = c.string(a, "wrist_joint", p, default=None)
        n = len(joints) if joints is not None else None
        per_joint = f"one per joint of {p}.joints"
        home = c.numbers(a, "home", p, length=n, what=per_joint)
        narrowed = {k: c.numbers(a, k, p, None, length=n, what=per_joint) for k in _LIMIT_KEYS}
        urdf = self.model_of(model, f"{p}.model")
        names.urdf = urdf
        if urdf is None or joints is None:
            return None
        label = urdf_label(urdf)
        ok = self.known_joints(urdf, joints, f"{p}.joints", label)
        if ok:
            names.joints = joints
        if tip is not None and tip not in urdf.links:
            c.error(f"{p}.tip_frame", f"link '{tip}' is not in {label}"
                                      f"{did_you_mean(tip, urdf.links)}")
            ok = False
        if wrist is not None and wrist not in urdf.joints:
            c.error(f"{p}.wrist_joint", f"joint '{wrist}' is not in {label}"
                                        f"{did_you_mean(wrist, urdf.joints)}")
            ok = False
        if not ok or tip is None or not self.chain_ok(urdf, joints, tip, wrist, p):
            return None
        names.tip, names.wrist = tip, wrist
        limits = self.limits(urdf, joints, narrowed, p)
        if limits is None or home is None or name is None or model is None:
            return None
        lower, upper, velocity, effort = limits
        home_ok = True
        for i, (q, lo, hi) in enumerate(zip(home, lower, upper, strict=True)):
            if not lo <= q <= hi:
                u = urdf.joints[joints[i]].unit
                c.error(f"{p}.home[{i}]", f"{fmt_number(q)} {u} is outside the limits of "
                                          f"'{joints[i]}' [{fmt_number(lo)}, {fmt_number(hi)}] "
                                          f"{u}")
                home_ok = False
        if not home_ok:
            return None
        return ArmSpec(name=name, model=model, joints=joints, tip_frame=tip, wrist_joint=wrist,
                       lower=lower, upper=upper, velocity_limits=velocity, effort_limits=effort,
                       home=home)

    def known_joints(self, urdf: UrdfModel, joints: Sequence[str], path: str,
                     label: str) -> bool:
        """Every joint is in the model file and can move (revolute, continuous, prismatic)."""
        ok = True
        # Suggest only joints not listed already: a typo usually hides the missing one.
        unused = [k for k, v in urdf.joints.items() if v.movable and k not in joints]
        for i, j in enumerate(joints):
            if j not in urdf.joints:
                self.check.error(f"{path}[{i}]", f"joint '{j}' is not in {label}"
                                                 f"{did_you_mean(j, unused)}")
                ok = False
            elif not urdf.joints[j].movable:
                kind = urdf.joints[j].type or "of no type"
                self.check.error(f"{path}[{i}]", f"joint '{j}' is {kind} in {label}; it must "
                                                 "be revolute, continuous or prismatic")
                ok = False
        return ok

    def chain_ok(self, urdf: UrdfModel, joints: Sequence[str], tip: str, wrist: str | None,
                 p: str) -> bool:
        """Joints listed base to tip along one chain; wrist and tip below the last joint."""
        c = self.check
        ok = True
        for i in range(1, len(joints)):
            prev, cur = urdf.joints[joints[i - 1]], urdf.joints[joints[i]]
            if not urdf.is_at_or_below(cur.parent, prev.child):
                c.error(f"{p}.joints[{i}]", f"joint '{cur.name}' does not follow "
                                            f"'{prev.name}' in the kinematic chain of "
                                            f"{urdf_label(urdf)}; list the joints from "
                                            "base to tip")
                ok = False
        last = urdf.joints[joints[-1]]
        if not urdf.is_at_or_below(tip, last.child):
            c.error(f"{p}.tip_frame", f"link '{tip}' is not below the arm's last joint "
                                      f"'{last.name}'")
            ok = False
        if wrist is not None and wrist != last.name:
            w = urdf.joints[wrist]
            if not urdf.is_at_or_below(w.parent, last.child) \
                    or not urdf.is_at_or_below(tip, w.child):
                c.error(f"{p}.wrist_joint", f"joint '{wrist}' is not between the arm's last "
                                            f"joint '{last.name}' and its tip '{tip}'")
                ok = False
        return ok

    def limits(self, urdf: UrdfModel, joints: Sequence[str],
               narrowed: Mapping[str, tuple[float, ...] | None], p: str,
               ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...],
                          tuple[float, ...]] | None:
        """Per joint, the model file's limits narrowed by the config's.

        Returns ``(lower, upper, velocity, effort)`` or ``None`` after reporting:
        a limit the model file lacks and the config does not give, a config
        limit wider than the file's, or ``lower >= upper``.
        """
        c = self.check
        n_errors = len(c.diagnostics)
        cols: dict[str, list[float]] = {k: [] for k in _LIMIT_KEYS}
        for i, jn in enumerate(joints):
            j = urdf.joints[jn]
            bounds = file_limits(j)
            merged: dict[str, float] = {}
            for key in _LIMIT_KEYS:
                given_all = narrowed[key]
                given = given_all[i] if given_all is not None else None
                file_value, default, is_upper = bounds[key]
                merged[key] = self.one_limit(key, given, file_value, default, is_upper,
                                             j, p, i, urdf_label(urdf))
            if merged["lower"] >= merged["upper"]:
                from_config = narrowed["lower"] is not None or narrowed["upper"] is not None
                where = f"{p}.lower[{i}]" if from_config else f"{p}.joints[{i}]"
                source = "" if from_config else f" in {urdf_label(urdf)}"
                c.error(where, f"inconsistent limits of '{jn}'{source}: lower "
                               f"{fmt_number(merged['lower'])} >= upper "
                               f"{fmt_number(merged['upper'])} {j.unit}")
            for key in _LIMIT_KEYS:
                cols[key].append(merged[key])
        if len(c.diagnostics) > n_errors:
            return None
        return (tuple(cols["lower"]), tuple(cols["upper"]), tuple(cols["velocity_limits"]),
                tuple(cols["effort_limits"]))

    def one_limit(self, key: str, given: float | None, file_value: float | None,
                  default: float | None, is_upper: bool, joint: UrdfJoint, p: str, i: int,
                  label: str) -> float:
        c = self.check
        what = {"lower": "lower limit", "upper": "upper limit",
                "velocity_limits": "velocity limit", "effort_limits": "effort limit"}[key]
        unit = {"lower": joint.unit, "upper": joint.unit, "velocity_limits": f"{joint.unit}/s",
                "effort_limits": "N" if joint.unit == "m" else "N m"}[key]
        if given is None:
            if default is None:
                c.error(f"{p}.joints[{i}]", f"joint '{joint.name}' has no {what} in {label}; "
                                            f"give it in {p}.{key}")
                return math.nan
            return default
        if key in ("velocity_limits", "effort_limits") and given <= 0:
            c.error(f"{p}.{key}[{i}]", f"must be > 0 {unit}, got {fmt_number(given)} {unit}")
        elif file_value is not None and (given > file_value if is_upper else given < file_value):
            c.error(f"{p}.{key}[{i}]",
                    f"{fmt_number(given)} {unit} is {'above' if is_upper else 'below'} the "
                    f"{what} of '{joint.name}' in {label} ({fmt_number(file_value)} {unit}); "
                    "an embodiment may only narrow the model file's limits")
        return given

    # ------------------------------------------------------------------ grippers
    def grippers(self, data: Mapping[str, Any],
                 arms: Mapping[str, ArmSpec] | None) -> tuple[GripperSpec, ...] | None:
        c = self.check
        out: list[GripperSpec] = []
        ok = True
        seen: dict[str, str] = {}
        owner: dict[str, str] = {}  # arm -> path of its gripper
        for p, g in c.tables(data, "grippers", ""):
            c.unknown_keys(g, p, _GRIPPER_KEYS)
            name = c.string(g, "name", p)
            c.unique_name(name, p, seen, "gripper")
            arm = c.string(g, "arm", p)
            if arm is not None and arm not in self.arm_names:
                c.error(f"{p}.arm", f"arm '{arm}' is not declared in [[arms]]"
                                    f"{did_you_mean(arm, self.arm_names)}")
                arm = None
            elif arm is not None and arm in owner:
                c.error(f"{p}.arm", f"arm '{arm}' already has a gripper ({owner[arm]}); "
                                    "an arm carries at most one")
            elif arm is not None:
                owner[arm] = p
            gripper = self.gripper(g, p, name, arm)
            if gripper is None:
                ok = False
            else:
                out.append(gripper)
        return tuple(out) if ok else None

    def gripper(self, g: Mapping[str, Any], p: str, name: str | None,
                arm: str | None) -> GripperSpec | None:
        c = self.check
        n_errors = len(c.diagnostics)
        gtype = c.string(g, "type", p)
        if gtype is not None and gtype not in GRIPPER_TYPES:
            c.error(f"{p}.type", f"unknown gripper type '{gtype}'"
                                 f"{did_you_mean(gtype, GRIPPER_TYPES)}; known: "
                                 + ", ".join(GRIPPER_TYPES))
        joints = c.strings(g, "joints", p)
        fingers = c.strings(g, "finger_links", p)
        tactile = c.strings(g, "tactile_links", p, default=(), nonempty=False)
        max_width = c.number(g, "max_width", p, unit="m", gt=0.0)
        min_width = c.number(g, "min_width", p, unit="m", ge=0.0)
        if max_width is not None and min_width is not None and not min_width < max_width:
            c.error(f"{p}.min_width", f"must be less than max_width ({fmt_number(min_width)} m "
                                      f">= {fmt_number(max_width)} m)")
        max_force = c.number(g, "max_force", p, unit="N", gt=0.0)
        max_speed = c.number(g, "max_speed", p, unit="m/s", gt=0.0)
        friction = c.number(g, "finger_friction", p, 1.0, gt=0.0)
        given = {k: c.number(g, k, p, unit="m", gt=None if k == "finger_reach" else 0.0)
                 if k in g else None for k in GEOMETRY_KEYS}
        if tactile is not None and fingers is not None:
            for i, link in enumerate(tactile):
                if link not in fingers:
                    c.error(f"{p}.tactile_links[{i}]",
                            f"'{link}' is not one of {p}.finger_links")
        geometry: FingerGeometry | None = None
        if arm is not None and joints is not None and fingers is not None \
                and self.gripper_names(arm, joints, fingers, p):
            names = self.arm_names[arm]
            if names.urdf is not None and names.joints is not None and names.tip is not None:
                ctx = GripperContext(names.urdf, names.path, names.joints, names.tip,
                                     names.wrist)
                geometry = check_gripper(c, ctx, p, joints, fingers, min_width, max_width, given)
        if len(c.diagnostics) > n_errors or arm is None or name is None or joints is None \
                or fingers is None or tactile is None or max_width is None \
                or min_width is None or max_force is None or max_speed is None \
                or friction is None or geometry is None:
            return None
        return GripperSpec(name=name, arm=arm, type="parallel", joints=joints,
                           finger_links=fingers, tactile_links=tactile, max_width=max_width,
                           min_width=min_width, max_force=max_force, max_speed=max_speed,
                           finger_friction=friction, palm_depth=geometry.palm_depth,
                           finger_reach=geometry.finger_reach, pad_length=geometry.pad_length,
                           finger_width=geometry.finger_width)

    def gripper_names(self, arm: str, joints: Sequence[str], fingers: Sequence[str],
                      p: str) -> bool:
        """Finger joints and links exist in the arm's model, below the arm's last joint.

        Returns whether all of them do (so the gripper contract can be checked).
        """
        c = self.check
        n_errors = len(c.diagnostics)
        names = self.arm_names[arm]
        urdf = names.urdf
        if urdf is None:
            return False  # the arm's model is wrong: reported with the arm
        label = urdf_label(urdf)
        if self.known_joints(urdf, joints, f"{p}.joints", label) and names.joints:
            last = urdf.joints[names.joints[-1]]
            for i, j in enumerate(joints):
                if j in names.joints:
                    c.error(f"{p}.joints[{i}]", f"joint '{j}' is one of arm '{arm}''s joints")
                elif not urdf.is_at_or_below(urdf.joints[j].parent, last.child):
                    c.error(f"{p}.joints[{i}]", f"joint '{j}' is not below arm '{arm}''s "
                                                f"last joint '{last.name}'")
        for i, link in enumerate(fingers):
            if link not in urdf.links:
                c.error(f"{p}.finger_links[{i}]", f"link '{link}' is not in {label}"
                                                  f"{did_you_mean(link, urdf.links)}")
        return len(c.diagnostics) == n_errors and names.joints is not None

    # ------------------------------------------------------------------ small tables
    def str_table(self, data: Mapping[str, Any], key: str) -> dict[str, str] | None:
        """``roles`` (hand role -> declared arm) or ``skills`` (abstract -> implementation).

        ``[roles]`` is required. ``[skills]`` lists only what differs from the
        identity mapping (an abstract skill not in it runs the registered skill
        of the same name, :meth:`EmbodimentSpec.implementation`); each value must
        name a registered skill (one registered before the embodiment is loaded).
        """
        c = self.check
        table = c.table(data, key, "", required=key == "roles")
        if table is None:
            return None
        known = registry.specs() if key == "skills" else {}
        out: dict[str, str] = {}
        for k in table:
            value = c.string(table, k, key)
            if value is None:
                continue
            if key == "roles" and value not in self.arm_names:
                c.error(f"{key}.{k}", f"arm '{value}' is not declared in [[arms]]"
                                      f"{did_you_mean(value, self.arm_names)}")
                continue
            if key == "skills" and value not in known:
                c.error(f"{key}.{k}", f"'{value}' is not a registered skill"
                                      f"{did_you_mean(value, known)}; registered: "
                                      f"{', '.join(known)}")
                continue
            out[k] = value
        if key == "roles" and not table:
            c.error(key, "declare at least one hand role, for example primary = \"arm\"")
            return None
        return out if len(out) == len(table) else None

    def substitutions(self, data: Mapping[str, Any]) -> dict[str, tuple[str, ...]] | None:
        """``[substitutions]``: abstract skill -> the skills run instead, in order.

        Each step is a skill name, or an inline table ``{ skill = "place",
        target = "$set_down", hand = "$giver" }`` that also maps the step's
        parameters: ``"$name"`` takes the state's value of ``name`` (a
        parameter or hand port), anything else is a literal. The mappings go to
        :attr:`substitution_params` (one dict per step, empty for a bare name).
        """
        c = self.check
        self.substitution_params: dict[str, tuple[dict[str, Any], ...]] = {}
        table = c.table(data, "substitutions", "")
        if table is None:
            return None
        out: dict[str, tuple[str, ...]] = {}
        for k, value in table.items():
            kp = join_path("substitutions", k)
            if not isinstance(value, list) or not value:
                c.error(kp, "expected an array of strings (skill names) or inline tables "
                            "{ skill = \"...\", param = \"$state_param\" }, at least one")
                continue
            names: list[str] = []
            maps: list[dict[str, Any]] = []
            for i, step in enumerate(value):
                where = f"{kp}[{i}]"
                if isinstance(step, str) and step:
                    names.append(step)
                    maps.append({})
                elif isinstance(step, dict) and isinstance(step.get("skill"), str) \
                        and step["skill"]:
                    bad = [n for n, v in step.items()
                           if not isinstance(v, str | int | float | bool)]
                    if bad:
                        c.error(where, f"parameter(s) {bad}: expected a string, number or "
                                       "boolean")
                        continue
                    names.append(step["skill"])
                    maps.append({n: v for n, v in step.items() if n != "skill"})
                else:
                    c.error(where, "expected a skill name or an inline table with a "
                                   "'skill' key, e.g. { skill = \"place\", target = "
                                   "\"$set_down\" }")
            if len(names) == len(value):
                out[k] = tuple(names)
                self.substitution_params[k] = tuple(maps)
        return out if len(out) == len(table) else None

    def sensors(self, data: Mapping[str, Any]) -> SensorNoise | None:
        c = self.check
        t = c.table(data, "sensors", "")
        if t is None:
            return None
        c.unknown_keys(t, "sensors", _SENSOR_KEYS)
        d = SensorNoise()
        vision = c.number(t, "vision_position_std", "sensors", d.vision_position, unit="m", ge=0)
        force = c.number(t, "force_std", "sensors", d.force, unit="N", ge=0)
        joint = c.number(t, "joint_position_std", "sensors", d.joint_position, unit="rad", ge=0)
        if vision is None or force is None or joint is None:
            return None
        return SensorNoise(vision_position=vision, joint_position=joint, force=force)

    def controller(self, data: Mapping[str, Any]) -> ControllerSpec | None:
        c = self.check
        t = c.table(data, "controller", "")
        if t is None:
            return None
        c.unknown_keys(t, "controller", _CONTROLLER_KEYS)
        d = ControllerSpec()
        dt = c.number(t, "physics_dt", "controller", d.physics_dt, unit="s", gt=0)
        sub = c.integer(t, "control_substeps", "controller", d.control_substeps, ge=1)
        kp = c.number(t, "position_gain", "controller", d.position_gain, gt=0)
        kv = c.number(t, "velocity_gain", "controller", d.velocity_gain, ge=0)
        step = c.number(t, "max_joint_step", "controller", d.max_joint_step, unit="rad", gt=0)
        margin = c.number(t, "rate_margin", "controller", d.rate_margin, ge=1)
        if (dt is None or sub is None or kp is None or kv is None or step is None
                or margin is None):
            return None
        return ControllerSpec(physics_dt=dt, control_substeps=sub, position_gain=kp,
                              velocity_gain=kv, max_joint_step=step, rate_margin=margin)

    def workcell(self, data: Mapping[str, Any]) -> WorkcellSpec | None:
        c = self.check
        t = c.table(data, "workcell", "")
        if t is None:
            return None
        c.unknown_keys(t, "workcell", _WORKCELL_KEYS)
        d = WorkcellSpec()
        size = c.numbers(t, "table_size", "workcell", d.table_size, length=3,
                         what="x, y, z extents in m", unit="m", gt=0)
        center = c.numbers(t, "table_center", "workcell", d.table_center_xy, length=2,
                           what="x, y in m", unit="m")
        friction = c.number(t, "table_friction", "workcell", d.table_friction, ge=0)
        if size is None or center is None or friction is None:
            return None
        return WorkcellSpec(table_size=(size[0], size[1], size[2]),
                            table_center_xy=(center[0], center[1]), table_friction=friction)
