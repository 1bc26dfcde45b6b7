"""Reachability up front: which arm reaches a task's targets in the believed scene.

Before anything runs, the compiler can say that a state's target lies out of
every arm's reach (``forethought compile`` and ``forethought validate
--embodiment`` print it as a located warning), and it can give a hand role
declared ``<hand role="..." arm="any"/>`` to the arm that reaches that role's
targets.

**A state's targets** are the scene positions of its parameters of type
``object``, ``marker`` or ``target`` (plus the state's ``offset`` parameter
when the skill takes one), the tip kept at least :data:`MIN_TIP_HEIGHT` above
the table. Robot-independent: nothing here is tuned to one arm.

**Reachable** means that some grasp orientation has an inverse-kinematics
solution within the joint limits, found in two steps:

1. a sure bound: a point farther from the arm's first joint than the sum of
   the lengths of its links (joint origin to joint origin, then to the tip
   frame) is out of reach whatever the posture (triangle inequality);
2. inside that sphere, damped least squares (``ArmKinematics.ik_dls``, the
   skills' kinematics): first for the tip position alone, from the home
   posture and a random one (no solution: out of reach); then from that
   solution and from home, for the position with each candidate orientation:
   top-down at two yaws a quarter turn apart, and horizontal, pointing away
   from the arm's first joint, closing horizontally or vertically.

The check is a cheap necessary condition for a grasp, not a grasp plan: a
target it accepts may still fail for other reasons (collisions, grasp
geometry), and a target near the boundary of the workspace that DLS misses is
reported as a warning, never as an error.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from forethought.architecture.interfaces import EmbodimentSpec, SceneSpec, SkillSpec
from forethought.architecture.interfaces.errors import Diagnostic
from forethought.architecture.taskformat.model import State, Task

#: Lowest tip height (m above the table top) a target is checked at.
MIN_TIP_HEIGHT = 0.02
#: IK tolerances (m, rad) for "reached".
POSITION_TOL = 0.003
ROTATION_TOL = 0.03
#: Yaws (rad) of the top-down candidates: a parallel gripper repeats after a half turn.
TOP_YAWS = (0.0, math.pi / 2.0)
#: Seed postures beside the arm's home: random ones from this seed, within the limits.
SEED = 0
RANDOM_SEEDS = 1
#: DLS iterations per attempt.
ITERATIONS = 60

NAME_TYPES = ("object", "marker", "target")


@dataclass(frozen=True)
class Target:
    """One point a state's hand must reach: ``name`` in the scene, at ``position`` (3,) m."""

    name: str
    position: tuple[float, float, float]


@dataclass(frozen=True)
class Reach:
    """Whether ``arm`` reaches a point: ``distance`` (m) from its first joint, ``bound``
    (m) the sum of its link lengths, ``how`` the orientation that reached it."""

    arm: str
    reachable: bool
    distance: float
    bound: float
    how: str = ""


@dataclass(frozen=True)
class RoleChoice:
    """The arm chosen for a role declared ``arm="any"``, and why."""

    role: str
    arm: str
    reason: str


def top_down(yaw: float) -> np.ndarray:
    """Tip rotation (3, 3) pointing down, ``Rz(yaw) Rx(pi)`` (docs/embodiments.md)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([1.0, -1.0, -1.0])


def horizontal(direction: np.ndarray, vertical_closing: bool) -> np.ndarray:
    """Tip rotation (3, 3) with z along the horizontal ``direction``; y horizontal or up."""
    z = np.array([direction[0], direction[1], 0.0])
    z /= max(float(np.linalg.norm(z)), 1e-9)
    y = np.array([0.0, 0.0, 1.0]) if vertical_closing else np.cross(np.array([0.0, 0.0, 1.0]), z)
    return np.column_stack((np.cross(y, z), y, z))


class ArmReach:
    """The reach of one arm: the sure bound and the IK check, with a cache per point.

    Parameters
    ----------
    kin : forethought.skills.kinematics.ArmKinematics
        The arm's kinematics (world frame).
    home : sequence of float, shape (n,)
        The arm's home posture (rad), the first IK seed.
    """

    def __init__(self, kin: Any, home: Iterable[float]) -> None:
        self.kin = kin
        self.name = str(kin.arm.name)
        model = kin.model
        self.origin = np.asarray(model.jointPlacements[1].translation, dtype=float).copy()
        links = sum(float(np.linalg.norm(model.jointPlacements[j].translation))
                    for j in range(2, model.njoints))
        tip = float(np.linalg.norm(model.frames[kin.tip_id].placement.translation))
        self.bound = links + tip
        rng = np.random.default_rng(SEED)
        lower, upper = np.asarray(kin.lower), np.asarray(kin.upper)
        self.seeds = [np.clip(np.asarray(tuple(home), dtype=float), lower, upper)]
        self.seeds += [rng.uniform(lower, upper) for _ in range(RANDOM_SEEDS)]
        self._cache: dict[tuple[float, float, float], Reach] = {}

    def reach(self, point: Iterable[float]) -> Reach:
        """Whether the tip can be at ``point`` (3,) m, world frame, with a grasp orientation."""
        p = np.asarray(tuple(point), dtype=float)
        key = (round(float(p[0]), 4), round(float(p[1]), 4), round(float(p[2]), 4))
        hit = self._cache.get(key)
        if hit is None:
            hit = self._solve(p)
            self._cache[key] = hit
        return hit

    def _solve(self, p: np.ndarray) -> Reach:
        distance = float(np.linalg.norm(p - self.origin))
        if distance > self.bound:
            return Reach(self.name, False, distance, self.bound, "beyond the link lengths")
        near = None
        for seed in self.seeds:
            ik = self.kin.ik_dls(seed, p, None, damping=0.05, max_iterations=ITERATIONS,
                                 position_tol=POSITION_TOL)
            if ik.position_error <= POSITION_TOL:
                near = ik.q
                break
        if near is None:
            return Reach(self.name, False, distance, self.bound, "no posture puts the tip there")
        outward = p - self.origin
        candidates = [(f"top-down, yaw {yaw:.2f} rad", top_down(yaw)) for yaw in TOP_YAWS]
        candidates += [("from the side, closing horizontally", horizontal(outward, False)),
                       ("from the side, closing vertically", horizontal(outward, True))]
        for how, rotation in candidates:
            for seed in (near, self.seeds[0]):
                ik = self.kin.ik_dls(seed, p, rotation, damping=0.05, max_iterations=ITERATIONS,
                                     position_tol=POSITION_TOL, rotation_tol=ROTATION_TOL)
                if ik.position_error <= POSITION_TOL and ik.rotation_error <= ROTATION_TOL:
                    return Reach(self.name, True, distance, self.bound, how)
        return Reach(self.name, False, distance, self.bound, "no grasp orientation reaches it")


def arm_reaches(embodiment: EmbodimentSpec) -> dict[str, ArmReach]:
    """An :class:`ArmReach` per arm of ``embodiment`` (kinematics from the skills, cached)."""
    from forethought.skills.kinematics import kinematics_for

    kins = kinematics_for(embodiment)
    return {a.name: ArmReach(kins[a.name], a.home) for a in embodiment.arms}


# --------------------------------------------------------------------------- targets


def state_targets(state: State, scene: SceneSpec, spec: SkillSpec | None) -> list[Target]:
    """The points ``state``'s hand must reach (see the module docstring)."""
    if spec is None or state.kind != "action":
        return []
    places = {o.name: o.pose.position for o in scene.objects}
    places.update({m.name: m.pose.position for m in scene.markers})
    offset = (0.0, 0.0, 0.0)
    types = {p.name: p.type for p in spec.params}
    if types.get("offset") == "vec3" and "offset" in state.params:
        offset = tuple(float(v) for v in state.params["offset"])  # type: ignore[assignment]
    out: list[Target] = []
    for name, value in state.params.items():
        if types.get(name) not in NAME_TYPES or str(value) not in places:
            continue
        x, y, z = (float(c) for c in places[str(value)])
        point = (x + offset[0], y + offset[1], max(z + offset[2], MIN_TIP_HEIGHT))
        target = Target(str(value), point)
        if target not in out:
            out.append(target)
    return out


def role_targets(task: Task, specs: Mapping[str, SkillSpec]) -> dict[str, list[Target]]:
    """Hand role -> the targets of every state acting with that role (in task order)."""
    out: dict[str, list[Target]] = {}
    for _, state in task.walk():
        role = state.params.get("hand") if state.kind == "action" else None
        if role is None:
            continue
        for t in state_targets(state, task.scene, specs.get(state.skill or "")):
            bucket = out.setdefault(str(role), [])
            if t not in bucket:
                bucket.append(t)
    return out


def _where(t: Target) -> str:
    return f"'{t.name}' at ({', '.join(f'{c:.2f}' for c in t.position)}) m"


# --------------------------------------------------------------------------- arm="any"


def choose_arms(task: Task, embodiment: EmbodimentSpec, specs: Mapping[str, SkillSpec],
                keep: Collection[str] = (),
                reaches: Mapping[str, ArmReach] | None = None,
                ) -> tuple[EmbodimentSpec, list[RoleChoice]]:
    """Give each role the task declares ``arm="any"`` (and ``keep`` does not fix) an arm.

    The arm is the one that reaches the most of the role's targets; among
    equals, the arm the embodiment maps the role to, then the one nearest to
    the targets. Arms that the task's other roles use are not taken. Returns
    the embodiment with its roles remapped, and the choices.
    """
    free = [r for r in task.any_hands if r not in keep]
    if not free or not embodiment.arms:
        return embodiment, []
    reaches = reaches if reaches is not None else arm_reaches(embodiment)
    targets = role_targets(task, specs)
    roles = dict(embodiment.roles)
    taken = {roles[r] for r in task.hands if r not in free and r in roles}
    choices = []
    for role in free:
        arms = [a.name for a in embodiment.arms if a.name not in taken] or \
            [a.name for a in embodiment.arms]
        wanted = targets.get(role, [])
        results = {a: [reaches[a].reach(t.position) for t in wanted] for a in arms}

        def rank(arm: str, results: dict[str, list[Reach]] = results,
                 role: str = role) -> tuple[int, int, float]:
            rs = results[arm]
            return (-sum(r.reachable for r in rs), 0 if roles.get(role) == arm else 1,
                    sum(r.distance for r in rs))

        arm = min(arms, key=rank)
        roles[role] = arm
        taken.add(arm)
        choices.append(RoleChoice(role, arm, _reason(arm, arms, wanted, results)))
    return replace(embodiment, roles=roles), choices


def _reason(arm: str, arms: list[str], wanted: list[Target],
            results: Mapping[str, list[Reach]]) -> str:
    if not wanted:
        return f"no state of the role names a target; {arm} is the first free arm"
    parts = []
    for a in [arm] + [x for x in arms if x != arm]:
        missed = [t.name for t, r in zip(wanted, results[a], strict=True) if not r.reachable]
        if not missed:
            parts.append(f"{a} reaches {', '.join(dict.fromkeys(t.name for t in wanted))}")
        else:
            parts.append(f"{a} does not reach {', '.join(dict.fromkeys(missed))}")
    return "; ".join(parts)


# --------------------------------------------------------------------------- warnings


def reach_warnings(task: Task, embodiment: EmbodimentSpec, arms: Mapping[str, str | None],
                   specs: Mapping[str, SkillSpec],
                   reaches: Mapping[str, ArmReach] | None = None) -> list[Diagnostic]:
    """A located warning for every state target out of reach of the state's arm.

    ``arms`` maps state paths to the arm each acts with (the compiler's
    resolution); states without an arm are skipped.
    """
    reaches = reaches if reaches is not None else arm_reaches(embodiment)
    out: list[Diagnostic] = []
    for path, state in task.walk():
        arm = arms.get(path)
        if arm is None or arm not in reaches:
            continue
        for t in state_targets(state, task.scene, specs.get(state.skill or "")):
            r = reaches[arm].reach(t.position)
            if r.reachable:
                continue
            others = [a for a, ar in reaches.items() if a != arm and ar.reach(t.position).reachable]
            hint = (f"; arm {', '.join(others)} reaches it (map the role to it, or declare "
                    f"<hand role=... arm=\"any\"/>)" if others else
                    "; move the target closer or use a robot that reaches it")
            why = (f"{r.distance:.2f} m from its first joint, beyond the {r.bound:.2f} m its "
                   "links span" if r.distance > r.bound else
                   f"{r.distance:.2f} m from its first joint; {r.how}")
            loc = state.loc
            out.append(Diagnostic(loc.file, loc.line, loc.col, (
                f"warning: state '{state.id}': target {_where(t)} is out of reach of arm "
                f"'{arm}' of '{embodiment.name}' for every grasp ({why}){hint}")))
    return out
