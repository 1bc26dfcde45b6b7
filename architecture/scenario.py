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
                             # position_offset = [dx, dy, dz] m, missing = false

    [[push]]                 # any number
    object = "cube"          # one object's name
    time = 3.0               # s of simulated time after the episode starts
    force = [0.0, 5.0, 0.0]  # N, world frame
    duration = 0.1           # s

Semantics (``simulator.reality.perturbed_objects``): perturbations apply in
file order and compose, so an object named in one entry also takes a ``"*"``
entry (scales multiply, offsets add). Object names are not checked against a
task here (a scenario is independent of tasks); the simulator does that when
it builds the real scene.

Errors are reported like embodiment errors: ``FILE[:LINE:COL]: key.path:
message``, every problem at once, in one :class:`EmbodimentError`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import forethought.simulator.scenarios
from forethought.architecture.configcheck import ConfigChecker, read_toml, resolve_config
from forethought.architecture.embodiment import check_format
from forethought.architecture.interfaces import ObjectPerturbation, Push, Scenario, SensorNoise

# The shipped files are package data of simulator.scenarios (pyproject.toml).
SCENARIOS_DIR = Path(str(forethought.simulator.scenarios.__file__)).resolve().parent
ALL_OBJECTS = "*"

_TOP_KEYS = ("format", "name", "description", "noise", "perturb", "push")
_NOISE_KEYS = ("vision_position", "force", "joint_position")
_PERTURB_KEYS = ("object", "mass_scale", "friction_scale", "size_scale", "position_offset",
                 "missing")
_PUSH_KEYS = ("object", "time", "force", "duration")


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
    if c.diagnostics or name is None or description is None or noise is None:
        return None
    return Scenario(name=name, description=description, perturbations=tuple(perturbations),
                    pushes=tuple(pushes), noise=noise)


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
        if obj is None or mass is None or friction is None or size is None or offset is None \
                or missing is None:
            continue
        out.append(ObjectPerturbation(object=obj, mass_scale=mass, friction_scale=friction,
                                      size_scale=size,
                                      position_offset=(offset[0], offset[1], offset[2]),
                                      missing=missing))
    return out


def _read_pushes(c: ConfigChecker, data: Mapping[str, Any]) -> list[Push]:
    out: list[Push] = []
    for p, t in c.tables(data, "push", ""):
        c.unknown_keys(t, p, _PUSH_KEYS)
        obj = c.string(t, "object", p)
        if obj == ALL_OBJECTS:
            c.error(f"{p}.object", "a push acts on one object; give its name, not '*'")
            obj = None
        time = c.number(t, "time", p, unit="s", ge=0)
        force = c.numbers(t, "force", p, length=3, what="fx, fy, fz in N", unit="N")
        duration = c.number(t, "duration", p, 0.1, unit="s", gt=0)
        if obj is None or time is None or force is None or duration is None:
            continue
        out.append(Push(object=obj, time=time, force=(force[0], force[1], force[2]),
                        duration=duration))
    return out
