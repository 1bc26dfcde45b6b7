"""Load and validate a scenario: how the "real" world differs from the robot's belief.

A scenario (DESIGN.md, "Predict, act, perceive") is a TOML file::

    format = 1
    name = "heavy_object"
    description = "The cube is five times heavier than the robot believes."

    [noise]                  # optional: what reality's sensors add (default SensorNoise())
    vision_position = 0.002  # m, standard deviation of each observed position coordinate
    force = 0.2              # N, wrist force and tactile
    joint_position = 0.0     # rad

    [[perturb]]              # any number; at most one per object name
    object = "*"             # an object name of the task, or "*" for every object
    mass_scale = 5.0         # also size_scale (> 0), friction_scale (>= 0),
                             # position_offset = [dx, dy, dz] m, missing = false,
                             # yaw_offset = 0.0 rad (about world z, |yaw| <= pi),
                             # fixed = false (held to the table: cannot be lifted)

    [[push]]                 # any number
    object = "cube"          # one object's name ("*": every object, with `within` only)
    time = 3.0               # s of simulated time after the episode starts (with
                             # `within`: the earliest start, default 0)
    within = 0.2             # m, optional: start once a robot link is this close
    force = [0.0, 5.0, 0.0]  # N, world frame; or move = [dx, dy, dz] m: slide it so far
    duration = 0.1           # s

    [[obstacle]]             # any number: objects in reality that the task (the belief)
    name = "bottle"          # does not hold; a name not used by the task's objects
    shape = "cylinder"       # box, cylinder or sphere
    size = [0.04, 0.20]      # as a task's object: box [x, y, z], cylinder [radius,
                             # height], sphere [radius], m
    position = [0.42, 0.0]   # m, world frame (origin: centre of the table top): [x, y]
                             # stands it on the table, [x, y, z] puts its centre there
    rpy = [0.0, 0.0, 0.0]    # rad, fixed axes x then y then z (optional)
    seen_within = 0.5        # m: vision sees it once any robot link is this close
    next_to = "cube"         # optional, an object of the task ("*": its first object):
                             # position = [dx, dy] is then from that object, on the table
    gap = 0.04               # m, optional with next_to: position is then a direction only,
                             # and the obstacle stands this far from the object's side

    [[expect]]               # any number: the surprises the scenario should raise
    level = 1                # 1, 2 or 3
    channel = "skill:load"   # a channel, or a pattern of them ("object_position:*")

Semantics (``simulator.reality.perturbed_objects``): perturbations apply in
file order and compose, so an object named in one entry also takes a ``"*"``
entry (scales multiply, offsets add). Object names are not checked against a
task here (a scenario is independent of tasks); the simulator does that when
it builds the real scene.

Errors are reported like embodiment errors: ``FILE[:LINE:COL]: key.path:
message``, every problem at once, in one :class:`EmbodimentError`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

import forethought.simulator.scenarios
from forethought.architecture.configcheck import (
    MISSING,
    ConfigChecker,
    read_toml,
    resolve_config,
)
from forethought.architecture.embodiment import check_format
from forethought.architecture.interfaces import (
    ExpectedSurprise,
    ObjectPerturbation,
    ObjectSpec,
    Pose,
    Push,
    Scenario,
    SensorNoise,
    Shape,
    UnforeseenObject,
)
from forethought.architecture.interfaces.geometry import quat_from_rpy
from forethought.simulator.reality import vertical_half_extent

# The shipped files are package data of simulator.scenarios (pyproject.toml).
SCENARIOS_DIR = Path(str(forethought.simulator.scenarios.__file__)).resolve().parent
ALL_OBJECTS = "*"

_TOP_KEYS = ("format", "name", "description", "noise", "perturb", "push", "obstacle", "expect")
_NOISE_KEYS = ("vision_position", "force", "joint_position")
_PERTURB_KEYS = ("object", "mass_scale", "friction_scale", "size_scale", "position_offset",
                 "missing", "yaw_offset", "fixed")
_PUSH_KEYS = ("object", "time", "within", "force", "move", "duration")
_OBSTACLE_KEYS = ("name", "shape", "size", "position", "rpy", "seen_within", "next_to", "gap")
_EXPECT_KEYS = ("level", "channel")
#: Surprise levels (seed 003 fig. 3.1; architecture/interfaces/surprise.py).
_LEVELS = (1, 2, 3)
#: Shape -> how many numbers its size has, and what they are.
_SIZES = {"box": (3, "x, y, z extents in m"), "cylinder": (2, "radius, height in m"),
          "sphere": (1, "radius in m")}
#: m: default of [[obstacle]].seen_within (seed 004's deflection starts at d_max = 0.4 m).
SEEN_WITHIN = 0.5


def shipped_scenarios() -> dict[str, Path]:
    """Name -> path of every scenario shipped in ``simulator/scenarios/``."""
    return {p.stem: p for p in sorted(SCENARIOS_DIR.glob("*.toml"))}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and check a :class:`Scenario` from a shipped name or a TOML path.

    Raises :class:`EmbodimentError` listing every problem found.
    """
    path, shown = resolve_config(name_or_path, shipped_scenarios(), "scenario")
    source, data = read_toml(path, shown)
    check = ConfigChecker(shown, source)
    scenario = _read_scenario(check, data)
    check.raise_if_errors()
    assert scenario is not None  # no diagnostics means every part was read
    return scenario


def _read_scenario(c: ConfigChecker, data: Mapping[str, Any]) -> Scenario | None:
    if not check_format(c, data):
        return None
    c.unknown_keys(data, "", _TOP_KEYS)
    name = c.string(data, "name", "")
    description = c.string(data, "description", "", default="", nonempty=False)
    noise = _read_noise(c, data)
    perturbations = _read_perturbations(c, data)
    pushes = _read_pushes(c, data)
    obstacles = _read_obstacles(c, data)
    expect = _read_expect(c, data)
    if c.diagnostics or name is None or description is None or noise is None:
        return None
    return Scenario(name=name, description=description, perturbations=tuple(perturbations),
                    pushes=tuple(pushes), obstacles=tuple(obstacles), noise=noise,
                    expect=tuple(expect))


def _read_noise(c: ConfigChecker, data: Mapping[str, Any]) -> SensorNoise | None:
    t = c.table(data, "noise", "")
    if t is None:
        return None
    c.unknown_keys(t, "noise", _NOISE_KEYS)
    d = SensorNoise()
    vision = c.number(t, "vision_position", "noise", d.vision_position, unit="m", ge=0)
    force = c.number(t, "force", "noise", d.force, unit="N", ge=0)
    joint = c.number(t, "joint_position", "noise", d.joint_position, unit="rad", ge=0)
    if vision is None or force is None or joint is None:
        return None
    return SensorNoise(vision_position=vision, joint_position=joint, force=force)


def _read_perturbations(c: ConfigChecker, data: Mapping[str, Any]) -> list[ObjectPerturbation]:
    out: list[ObjectPerturbation] = []
    seen: dict[str, str] = {}
    for p, t in c.tables(data, "perturb", ""):
        c.unknown_keys(t, p, _PERTURB_KEYS)
        obj = c.string(t, "object", p)
        if obj is not None:
            if obj in seen:
                c.error(f"{p}.object", f"object '{obj}' is already perturbed at {seen[obj]}; "
                                       "put all of its changes in one [[perturb]]")
            else:
                seen[obj] = p
        mass = c.number(t, "mass_scale", p, 1.0, gt=0)
        friction = c.number(t, "friction_scale", p, 1.0, ge=0)
        size = c.number(t, "size_scale", p, 1.0, gt=0)
        offset = c.numbers(t, "position_offset", p, (0.0, 0.0, 0.0), length=3,
                           what="dx, dy, dz in m", unit="m")
        missing = c.boolean(t, "missing", p, False)
        yaw = c.number(t, "yaw_offset", p, 0.0, unit="rad")
        if yaw is not None and abs(yaw) > math.pi:
            # Catches degrees written where radians are meant (30 for 30 degrees).
            c.error(f"{p}.yaw_offset", f"must be within [-pi, pi] rad, got {yaw:g} rad "
                                       f"(30 degrees is {math.radians(30.0):.4f} rad)")
            yaw = None
        fixed = c.boolean(t, "fixed", p, False)
        if missing and fixed:
            c.error(f"{p}.fixed", "an object cannot be both missing and fixed to the table")
            fixed = None
        if None in (obj, mass, friction, size, offset, missing, yaw, fixed):
            continue
        assert obj is not None and mass is not None and friction is not None
        assert size is not None and offset is not None and yaw is not None
        out.append(ObjectPerturbation(object=obj, mass_scale=mass, friction_scale=friction,
                                      size_scale=size,
                                      position_offset=(offset[0], offset[1], offset[2]),
                                      missing=bool(missing), yaw_offset=yaw,
                                      fixed=bool(fixed)))
    return out


def _read_pushes(c: ConfigChecker, data: Mapping[str, Any]) -> list[Push]:
    out: list[Push] = []
    for p, t in c.tables(data, "push", ""):
        c.unknown_keys(t, p, _PUSH_KEYS)
        within = c.number(t, "within", p, unit="m", gt=0) if "within" in t else None
        obj = c.string(t, "object", p)
        if obj == ALL_OBJECTS and "within" not in t:
            c.error(f"{p}.object", "a push at a time acts on one object; give its name, not "
                                   "'*' ('*' with `within`: each object as a hand nears it)")
            obj = None
        # With `within`, time is only the earliest start: 0 unless given.
        time = c.number(t, "time", p, 0.0 if "within" in t else MISSING, unit="s", ge=0)
        if "force" in t and "move" in t:
            c.error(f"{p}.move", "give either force (N) or move (m), not both")
        if "force" not in t and "move" not in t:
            c.error(f"{p}.force", "required key is missing (or give move = [dx, dy, dz] m)")
        force = c.numbers(t, "force", p, (0.0, 0.0, 0.0), length=3, what="fx, fy, fz in N",
                          unit="N")
        move = (c.numbers(t, "move", p, length=3, what="dx, dy, dz in m", unit="m")
                if "move" in t else None)
        duration = c.number(t, "duration", p, 0.1, unit="s", gt=0)
        if obj is None or time is None or force is None or duration is None:
            continue
        if ("within" in t and within is None) or ("move" in t and move is None):
            continue
        out.append(Push(object=obj, time=time, force=(force[0], force[1], force[2]),
                        duration=duration, within=within,
                        move=None if move is None else (move[0], move[1], move[2])))
    return out


def _read_obstacles(c: ConfigChecker, data: Mapping[str, Any]) -> list[UnforeseenObject]:
    out: list[UnforeseenObject] = []
    seen: dict[str, str] = {}
    for p, t in c.tables(data, "obstacle", ""):
        c.unknown_keys(t, p, _OBSTACLE_KEYS)
        name = c.string(t, "name", p)
        if name == ALL_OBJECTS:
            c.error(f"{p}.name", "an obstacle needs a name of its own, not '*'")
            name = None
        c.unique_name(name, p, seen, "obstacle")
        shape = c.string(t, "shape", p)
        if shape is not None and shape not in _SIZES:
            c.error(f"{p}.shape", f"expected one of {', '.join(_SIZES)}, got '{shape}'")
            shape = None
        count, what = _SIZES[shape] if shape is not None else (None, "")
        size = c.numbers(t, "size", p, length=count, what=what, unit="m", gt=0)
        position = c.numbers(t, "position", p, what="x, y on the table or x, y, z, in m",
                             unit="m")
        if position is not None and len(position) not in (2, 3):
            c.error(f"{p}.position", f"expected 2 values (x, y: standing on the table) or 3 "
                                     f"(x, y, z of its centre), in m, got {len(position)}")
            position = None
        rpy = c.numbers(t, "rpy", p, (0.0, 0.0, 0.0), length=3,
                        what="roll, pitch, yaw in rad", unit="rad")
        within = c.number(t, "seen_within", p, SEEN_WITHIN, unit="m", ge=0)
        next_to = c.string(t, "next_to", p, None)
        if next_to is not None and position is not None and len(position) != 2:
            c.error(f"{p}.position", f"with next_to, expected 2 values (dx, dy from "
                                     f"'{next_to}', standing on the table), in m, got "
                                     f"{len(position)}")
            position = None
        gap = c.number(t, "gap", p, unit="m", ge=0) if "gap" in t else None
        if "gap" in t and "next_to" not in t:
            c.error(f"{p}.gap", "a gap is from an object: give next_to too")
            gap = None
        if gap is not None and position is not None and not any(position[:2]):
            c.error(f"{p}.position", "with gap, [dx, dy] is the direction from the object; "
                                     "it must not be [0, 0]")
            position = None
        if None in (name, shape, size, position, rpy, within) or ("next_to" in t
                                                                   and next_to is None) or (
                "gap" in t and gap is None):
            continue
        assert name is not None and shape is not None and size is not None
        assert position is not None and rpy is not None and within is not None
        quat = quat_from_rpy(rpy)
        kind = cast(Shape, shape)  # checked against _SIZES above
        if len(position) == 2:  # standing on the table (its top is z = 0)
            spec = ObjectSpec(name, kind, size, 0.0, 0.0, Pose((0.0, 0.0, 0.0), quat))
            position = (position[0], position[1], vertical_half_extent(spec))
        out.append(UnforeseenObject(name=name, shape=kind, size=size,
                                    position=(position[0], position[1], position[2]),
                                    orientation=quat, seen_within=within, next_to=next_to,
                                    gap=gap))
    return out


def _read_expect(c: ConfigChecker, data: Mapping[str, Any]) -> list[ExpectedSurprise]:
    out: list[ExpectedSurprise] = []
    for p, t in c.tables(data, "expect", ""):
        c.unknown_keys(t, p, _EXPECT_KEYS)
        level = c.integer(t, "level", p)
        if level is not None and level not in _LEVELS:
            c.error(f"{p}.level", f"expected a surprise level 1, 2 or 3, got {level}")
            level = None
        channel = c.string(t, "channel", p)
        if level is None or channel is None:
            continue
        out.append(ExpectedSurprise(level=level, channel=channel))
    return out
