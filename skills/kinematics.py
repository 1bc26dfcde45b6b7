"""Arm kinematics from the embodiment's model file: forward kinematics, Jacobians, fast IK.

:class:`ArmKinematics` holds a pinocchio model of one arm: the arm's model URDF
(``ModelSpec.urdf``, an absolute path) reduced to the arm's joints (every other
joint, for example the fingers, is locked at its neutral value) with the
model's base pose applied, so that every pose it returns is in the world frame.
Joint arrays are ordered as ``ArmSpec.joints`` (not pinocchio's order).

:func:`kinematics_for` builds (and caches, per process) one instance per arm of
an embodiment; the compiler/executor calls it once and puts the result into
``SkillContext.kinematics``.

The inverse kinematics here is damped least squares (DLS), meant for small
Cartesian steps within one control period (straight lifts, lowering); the
final-posture problem of a reach is solved by :mod:`skills.posture`.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from forethought.architecture.interfaces import ArmSpec, EmbodimentSpec, ModelSpec, Pose
from forethought.architecture.interfaces.geometry import (
    quat_to_matrix,  # re-exported: tests import it here
)


def yaw_of(quat: Sequence[float]) -> float:
    """Rotation about world z (rad) of an ``(x, y, z, w)`` quaternion (z-y-x Euler yaw)."""
    x, y, z, w = (float(v) for v in quat)
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def pose_to_se3(pose: Pose) -> pin.SE3:
    """The pinocchio SE3 of a :class:`Pose` (position m, quaternion x, y, z, w)."""
    return pin.SE3(quat_to_matrix(pose.orientation), np.asarray(pose.position, dtype=float))


def rotation_error(r_target: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Rotation vector (rad, world frame) that turns ``r`` into ``r_target``.

    Parameters
    ----------
    r_target, r : (3, 3) ndarray
        Rotation matrices in the world frame.

    Returns
    -------
    (3,) ndarray
        ``log3(r_target r^T)``: axis times angle, world frame.
    """
    return np.asarray(pin.log3(r_target @ r.T))


@dataclass(frozen=True)
class IkResult:
    """Outcome of :meth:`ArmKinematics.ik_dls`: ``q`` (rad), errors (m, rad), iterations."""

    q: np.ndarray
    position_error: float
    rotation_error: float
    iterations: int
    converged: bool


class ArmKinematics:
    """Kinematics of one arm of an embodiment, in the world frame (see module docstring).

    Parameters
    ----------
    embodiment : EmbodimentSpec
    arm : str
        Name of an arm of ``embodiment``.
    """

    def __init__(self, embodiment: EmbodimentSpec, arm: str) -> None:
        try:
            self.arm: ArmSpec = embodiment.arm(arm)
        except KeyError:
            names = [a.name for a in embodiment.arms]
            raise KeyError(f"ArmKinematics: arm '{arm}' not in embodiment "
                           f"'{embodiment.name}' (arms: {names})") from None
        self.model_spec: ModelSpec = embodiment.model(self.arm.model)
        full = pin.buildModelFromUrdf(self.model_spec.urdf)
        missing = [j for j in self.arm.joints if not full.existJointName(j)]
        if missing:
            raise ValueError(f"ArmKinematics: joints {missing} of arm '{arm}' are not in "
                             f"{self.model_spec.urdf}")
        # kg: what the wrist sensor carries (hand and fingers), from the model file.
        self.wrist_mass = (0.0 if self.arm.wrist_joint is None
                           else carried_mass(full, self.arm.wrist_joint))
        lock = [j for j in range(1, full.njoints) if full.names[j] not in self.arm.joints]
        model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
        if model.nq != len(self.arm.joints) or model.nv != len(self.arm.joints):
            raise ValueError(f"ArmKinematics: arm '{arm}' needs one-dof joints; the reduced "
                             f"model has nq={model.nq}, nv={model.nv} for "
                             f"{len(self.arm.joints)} joints")
        _apply_base_pose(model, pose_to_se3(self.model_spec.base_pose))
        self.model = model
        self.data = model.createData()
        # perm[i] = pinocchio q index of ArmSpec.joints[i]
        self.perm = np.array([model.joints[model.getJointId(j)].idx_q for j in self.arm.joints])
        if not model.existFrame(self.arm.tip_frame):
            raise ValueError(f"ArmKinematics: tip frame '{self.arm.tip_frame}' of arm '{arm}' "
                             f"is not a link of {self.model_spec.urdf}")
        self.tip_id = model.getFrameId(self.arm.tip_frame)
        self.lower = np.asarray(self.arm.lower, dtype=float)
        self.upper = np.asarray(self.arm.upper, dtype=float)
        self.velocity_limits = np.asarray(self.arm.velocity_limits, dtype=float)
        self.n = len(self.arm.joints)
        # Points that must stay above the table: the tip and the gripper's finger links.
        names = [self.arm.tip_frame]
        self.grippers = tuple(g for g in embodiment.grippers if g.arm == arm)
        for g in self.grippers:
            names += [f for f in g.finger_links if model.existFrame(f)]
        self.clearance_frames: tuple[str, ...] = tuple(dict.fromkeys(names))
        self.key: Hashable = _arm_key(embodiment, arm)

    # ----------------------------------------------------------------- conversions

    def to_pin(self, q: np.ndarray) -> np.ndarray:
        """Arm-ordered joint vector (n,) -> pinocchio-ordered configuration (nq,)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            raise ValueError(f"q: expected shape ({self.n},) for arm '{self.arm.name}', "
                             f"got {q.shape}")
        out = np.empty(self.n)
        out[self.perm] = q
        return out

    def frame_id(self, frame: str) -> int:
        if not self.model.existFrame(frame):
            raise KeyError(f"frame '{frame}' not in the model of arm '{self.arm.name}'")
        return int(self.model.getFrameId(frame))

    # ----------------------------------------------------------------- kinematics

    def fk(self, q: np.ndarray, frame: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Pose of the tip frame (or ``frame``) in the world.

        Parameters
        ----------
        q : (n,) array_like
            Joint angles (rad), ordered as ``ArmSpec.joints``.
        frame : str, optional
            A frame of the model; default the arm's tip frame.

        Returns
        -------
        position : (3,) ndarray, m
        rotation : (3, 3) ndarray
        """
        fid = self.tip_id if frame is None else self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, self.to_pin(q))
        m = pin.updateFramePlacement(self.model, self.data, fid)
        return m.translation.copy(), m.rotation.copy()

    def frame_positions(self, q: np.ndarray, frames: Sequence[str]) -> np.ndarray:
        """World positions (len(frames), 3) in m of several frames at joint angles ``q``."""
        pin.forwardKinematics(self.model, self.data, self.to_pin(q))
        out = np.empty((len(frames), 3))
        for i, f in enumerate(frames):
            out[i] = pin.updateFramePlacement(self.model, self.data, self.frame_id(f)).translation
        return out

    def clearance_points(self, q: np.ndarray) -> np.ndarray:
        """World positions (k, 3) of the points that must clear the table (tip, fingers)."""
        return self.frame_positions(q, self.clearance_frames)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Tip Jacobian (6, n): linear rows (m/rad) then angular rows, world-aligned axes.

        Columns are ordered as ``ArmSpec.joints``; the reference point is the tip.
        """
        qp = self.to_pin(q)
        j = pin.computeFrameJacobian(self.model, self.data, qp, self.tip_id,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return np.asarray(j)[:, self.perm]

    def ik_dls(
        self,
        q0: np.ndarray,
        position: np.ndarray,
        rotation: np.ndarray | None = None,
        *,
        damping: float = 0.02,
        max_iterations: int = 20,
        position_tol: float = 1e-4,
        rotation_tol: float = 1e-3,
        rotation_weight: float = 0.5,
    ) -> IkResult:
        """Damped-least-squares IK from ``q0`` toward a tip pose, for small steps.

        Each iteration solves ``dq = J^T (J J^T + damping^2 I)^-1 e`` for the
        stacked error ``e`` (position in m; rotation vector in rad scaled by
        ``rotation_weight`` m/rad) and clips ``q`` to the joint limits.

        Parameters
        ----------
        q0 : (n,) array_like
            Start joint angles (rad).
        position : (3,) array_like
            Target tip position, world frame (m).
        rotation : (3, 3) array_like, optional
            Target tip rotation; position only when omitted.

        Returns
        -------
        IkResult
        """
        q = np.clip(np.asarray(q0, dtype=float).copy(), self.lower, self.upper)
        target = np.asarray(position, dtype=float)
        lam2 = damping * damping
        ep, er = np.inf, 0.0
        for it in range(max_iterations + 1):
            p, r = self.fk(q)
            e_pos = target - p
            ep = float(np.linalg.norm(e_pos))
            if rotation is None:
                er = 0.0
                if ep <= position_tol:
                    return IkResult(q, ep, er, it, True)
                jac = self.jacobian(q)[:3]
                e = e_pos
            else:
                e_rot = rotation_error(np.asarray(rotation, dtype=float), r)
                er = float(np.linalg.norm(e_rot))
                if ep <= position_tol and er <= rotation_tol:
                    return IkResult(q, ep, er, it, True)
                jac = self.jacobian(q)
                jac[3:] *= rotation_weight
                e = np.concatenate([e_pos, rotation_weight * e_rot])
            if it == max_iterations:
                break
            dq = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * np.eye(len(e)), e)
            q = np.clip(q + dq, self.lower, self.upper)
        return IkResult(q, ep, er, max_iterations, False)


def tip_error(kin: ArmKinematics, q: np.ndarray, position: np.ndarray,
              rotation: np.ndarray | None = None) -> tuple[float, float]:
    """Position (m) and rotation (rad) error of the tip at ``q`` against a target."""
    p, r = kin.fk(q)
    er = 0.0 if rotation is None else float(np.linalg.norm(rotation_error(rotation, r)))
    return float(np.linalg.norm(np.asarray(position) - p)), er


def carried_mass(model: pin.Model, joint: str) -> float:
    """Mass (kg) of everything a joint carries: the links of its subtree, per the model file.

    For the wrist joint this is the hand (with fingers) whose weight the wrist
    sensor reads at rest. Works for a moving joint and for a fixed joint (whose
    child link pinocchio merges into the parent body but also records on the
    fixed joint's frame).

    Parameters
    ----------
    model : pinocchio.Model
        The full model, as loaded from the URDF.
    joint : str
        Name of a joint (moving or fixed) of the model.
    """
    kinds = (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT)
    root = model.getFrameId(joint) if model.existFrame(joint) else -1
    if root < 0 or model.frames[root].type not in kinds:
        raise ValueError(f"carried_mass: '{joint}' is not a joint of the model")
    if model.frames[root].type == pin.FrameType.JOINT:
        j = model.frames[root].parentJoint
        return float(sum(model.inertias[k].mass for k in model.subtrees[j]))

    def below(f: int) -> bool:
        while f != 0:
            if f == root:
                return True
            f = model.frames[f].parentFrame
        return False

    # Moving joints below the root: their bodies (which include the fixed links merged into
    # them). Fixed links merged into the root's own parent body: their recorded inertia.
    hang_on = model.frames[root].parentJoint
    total = 0.0
    for f, frame in enumerate(model.frames):
        if not below(f):
            continue
        if frame.type == pin.FrameType.JOINT:
            total += model.inertias[frame.parentJoint].mass
        elif frame.type == pin.FrameType.FIXED_JOINT and frame.parentJoint == hang_on:
            total += frame.inertia.mass
    return float(total)


def _apply_base_pose(model: pin.Model, base: pin.SE3) -> None:
    # Pre-multiply the placements of everything attached to the universe, so the
    # model's "world" is Forethought's world (table-top centre) rather than the robot base.
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = base * model.jointPlacements[j]
    for i in range(len(model.frames)):
        frame = model.frames[i]
        if frame.parentJoint == 0 and frame.name != "universe":
            frame.placement = base * frame.placement
            model.frames[i] = frame


def _arm_key(embodiment: EmbodimentSpec, arm: str) -> Hashable:
    a = embodiment.arm(arm)
    grippers = tuple(g for g in embodiment.grippers if g.arm == arm)
    return (embodiment.model(a.model), a, grippers)


_CACHE: dict[Hashable, ArmKinematics] = {}


def kinematics_for(embodiment: EmbodimentSpec) -> dict[str, ArmKinematics]:
    """One :class:`ArmKinematics` per arm of ``embodiment`` (name -> instance), cached per process.

    Two embodiments with the same model file, base pose and arm spec share an instance.
    """
    out: dict[str, ArmKinematics] = {}
    for a in embodiment.arms:
        key = _arm_key(embodiment, a.name)
        kin = _CACHE.get(key)
        if kin is None:
            kin = ArmKinematics(embodiment, a.name)
            _CACHE[key] = kin
        out[a.name] = kin
    return out


#: Smallest turn (rad) of the first joint for which an aimed start (:func:`aimed_start`) is
#: worth a second Pa solve.
AIM_TURN = 0.2


def aimed_start(kin: ArmKinematics, q0: np.ndarray, position: np.ndarray) -> np.ndarray | None:
    """``q0`` (n,) rad with the first joint turned so the tip faces ``position`` (3,) m.

    Pa (seed 000 eq. 6) minimises the distance to the start posture, so from a
    start facing away it keeps the first joint where it is and folds the rest
    of the arm round to the target, a posture that can sweep the elbow through
    whatever is beside the base (the other arm of a two-armed robot; issue 7,
    dual_panda seed 2: joint 1 at +2.57 rad, link 5 into the other arm). With
    the first joint turned to the target's bearing about its own axis the
    nearest posture is the arm stretched toward the target. None when the first
    joint is not revolute about a near-vertical axis, when the tip or target lies
    on that axis, or when the turn is below :data:`AIM_TURN`. The turn is taken
    within the joint's limits (the branch nearest the start, else clipped).
    """
    model = kin.model
    kind = model.joints[1].shortname()
    axes = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
    if kind not in axes:
        return None
    q0 = np.asarray(q0, dtype=float)
    pin.forwardKinematics(model, kin.data, kin.to_pin(q0))
    frame = kin.data.oMi[1]
    axis = np.asarray(frame.rotation)[:, axes[kind]]
    if abs(float(axis[2])) < 0.95:
        return None
    origin = np.asarray(frame.translation)

    def bearing(p: np.ndarray) -> np.ndarray:
        v = np.asarray(p, dtype=float) - origin
        return v - axis * float(np.dot(v, axis))

    a, b = bearing(kin.fk(q0)[0]), bearing(position)
    if np.linalg.norm(a) < 0.02 or np.linalg.norm(b) < 0.02:
        return None
    turn = float(np.arctan2(np.dot(axis, np.cross(a, b)), np.dot(a, b)))
    i = int(np.flatnonzero(kin.perm == model.joints[1].idx_q)[0])
    options = [q0[i] + turn + k * 2.0 * np.pi for k in (-1, 0, 1)]
    inside = [v for v in options if kin.lower[i] <= v <= kin.upper[i]]
    value = (min(inside, key=lambda v: abs(v - q0[i])) if inside
             else float(np.clip(q0[i] + turn, kin.lower[i], kin.upper[i])))
    if abs(value - q0[i]) < AIM_TURN:
        return None
    out = q0.copy()
    out[i] = value
    return out


def aimed_wrist(kin: ArmKinematics, q0: np.ndarray, rotation: np.ndarray, *,
                symmetric: bool = True) -> np.ndarray | None:
    """``q0`` (n,) rad with the last joint turned so the tip's x axis meets the target's.

    ``rotation`` (3, 3) is the target tip rotation; the tip's x axis and the
    target's (or its opposite, with ``symmetric``: a parallel gripper's half
    turn) are compared in the plane normal to the last joint's axis, and the
    joint takes the turn between them, within its limits (the nearest option,
    else clipped). A start for Pa's SQP (seed 000 eq. 6-8) where the
    orientation branch rows of a strict half turn leave it no step from θ0.
    None when the last joint is not revolute, its axis lies along the tip's x
    axis, or the turn is below :data:`AIM_TURN`.
    """
    model = kin.model
    j = model.njoints - 1
    kind = model.joints[j].shortname()
    axes = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
    if kind not in axes:
        return None
    q0 = np.asarray(q0, dtype=float)
    _, r_tip = kin.fk(q0)  # also leaves the joint placements of q0 in kin.data
    axis = np.asarray(kin.data.oMi[j].rotation)[:, axes[kind]]

    def flat(v: np.ndarray) -> np.ndarray:
        return v - axis * float(np.dot(v, axis))

    a = flat(r_tip[:, 0])
    if np.linalg.norm(a) < 0.2:
        return None
    goals = [np.asarray(rotation, dtype=float)[:, 0]]
    goals += [-goals[0]] if symmetric else []
    i = int(np.flatnonzero(kin.perm == model.joints[j].idx_q)[0])
    options = []
    for g in goals:
        b = flat(g)
        if np.linalg.norm(b) < 0.2:
            continue
        turn = float(np.arctan2(np.dot(axis, np.cross(a, b)), np.dot(a, b)))
        options += [q0[i] + turn + k * 2.0 * np.pi for k in (-1, 0, 1)]
    inside = [v for v in options if kin.lower[i] <= v <= kin.upper[i]]
    if not inside:
        return None
    value = min(inside, key=lambda v: abs(v - q0[i]))
    if abs(value - q0[i]) < AIM_TURN:
        return None
    out = q0.copy()
    out[i] = value
    return out


# --------------------------------------------------------------------------- reach bounds


@dataclass(frozen=True)
class ReachBounds:
    """How far a point rigid with the tip can get from a point no posture moves.

    ``shoulder`` (3,) m, world frame, is the origin of joint ``shoulder_joint``
    (the deepest joint whose origin lies on the axes before it, so it stays put);
    ``wrist`` (3,) m, tip frame, is the origin of joint ``wrist_joint`` (the
    shallowest joint whose origin lies on the axes after it, so it rides with the
    tip). Over every posture within the joint limits their distance stays within
    ``low``..``high`` (m): a tip pose that puts the wrist point outside has no
    posture at all (:func:`reach_gap`), whatever the solver.
    """

    shoulder: np.ndarray
    wrist: np.ndarray
    low: float
    high: float
    shoulder_joint: str
    wrist_joint: str


#: Postures sampled by :func:`reach_bounds` (each refined ones start from the extremes).
REACH_SAMPLES = 2000
REACH_REFINED = 6  # starts refined for each of the low and high ends
REACH_STEPS = 60  # projected-gradient steps of each refinement


def _joint_origins(kin: ArmKinematics, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World (J, 3) and tip-frame (J, 3) m origins of the reduced model's joints 1..J at q."""
    pin.forwardKinematics(kin.model, kin.data, kin.to_pin(q))
    tip = pin.updateFramePlacement(kin.model, kin.data, kin.tip_id)
    world = np.array([kin.data.oMi[j].translation for j in range(1, kin.model.njoints)])
    return world, np.array([tip.actInv(p) for p in world])


def reach_bounds(kin: ArmKinematics, rng: np.random.Generator | None = None
                 ) -> ReachBounds | None:
    """The :class:`ReachBounds` of an arm from its model, or None when it has no such points.

    The fixed and tip-rigid joint origins are found on 16 random postures (to
    1e-9 m); the distance range from :data:`REACH_SAMPLES` random postures, its
    ends then pushed outward by projected gradient steps (the joint limits kept)
    from the :data:`REACH_REFINED` most extreme. ``rng`` defaults to
    ``numpy.random.default_rng(0)``: the bounds are a property of the model, the
    same on every call. A sampled range can only be narrower than the true one,
    so :func:`reach_gap` callers keep a slack beyond it.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    qs = rng.uniform(kin.lower, kin.upper, size=(16, kin.n))
    origins = [_joint_origins(kin, q) for q in qs]
    world = np.array([w for w, _ in origins])
    local = np.array([t for _, t in origins])
    fixed = [j for j in range(world.shape[1]) if np.ptp(world[:, j], axis=0).max() < 1e-9]
    rigid = [j for j in range(world.shape[1]) if np.ptp(local[:, j], axis=0).max() < 1e-9]
    if not fixed or not rigid or max(fixed) >= min(rigid):
        return None
    s, w = max(fixed), min(rigid)
    shoulder, wrist = world[0, s].copy(), local[0, w].copy()
    joint = w + 1  # pinocchio's index of that joint (0 is the universe)

    def dist(q: np.ndarray) -> float:
        pin.forwardKinematics(kin.model, kin.data, kin.to_pin(q))
        return float(np.linalg.norm(kin.data.oMi[joint].translation - shoulder))

    samples = rng.uniform(kin.lower, kin.upper, size=(REACH_SAMPLES, kin.n))
    d = np.array([dist(q) for q in samples])
    ends = []
    for sign, order in ((-1.0, np.argsort(d)), (1.0, np.argsort(-d))):
        best = float(d[order[0]])
        for i in order[:REACH_REFINED]:
            best = (min if sign < 0 else max)(best, _push(kin, samples[i], joint, shoulder, sign))
        ends.append(best)
    names = [kin.model.names[j] for j in range(kin.model.njoints)]
    return ReachBounds(shoulder, wrist, ends[0], ends[1], names[s + 1], names[joint])


def _push(kin: ArmKinematics, q: np.ndarray, joint: int, shoulder: np.ndarray,
          sign: float) -> float:
    """Distance (m) of joint ``joint``'s origin from ``shoulder`` after REACH_STEPS projected
    gradient steps from ``q`` (n,) rad that raise it (``sign`` +1) or lower it (-1)."""
    q = np.array(q, dtype=float)
    step = 0.2  # rad per metre of gradient: a few degrees a step at arm's length
    best = np.inf if sign < 0 else -np.inf
    for _ in range(REACH_STEPS):
        qp = kin.to_pin(q)
        pin.computeJointJacobians(kin.model, kin.data, qp)
        v = np.asarray(kin.data.oMi[joint].translation) - shoulder
        dist = float(np.linalg.norm(v))
        best = min(best, dist) if sign < 0 else max(best, dist)
        jac = pin.getJointJacobian(kin.model, kin.data, joint,
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        grad = (v @ np.asarray(jac))[kin.perm] / max(dist, 1e-9)
        q = np.clip(q + sign * step * grad, kin.lower, kin.upper)
    return best


_REACH: dict[Hashable, ReachBounds | None] = {}


def reach_bounds_for(kin: ArmKinematics) -> ReachBounds | None:
    """:func:`reach_bounds` of an arm, computed on first use and cached for the process."""
    if kin.key not in _REACH:
        _REACH[kin.key] = reach_bounds(kin)
    return _REACH[kin.key]


def reach_gap(bounds: ReachBounds, position: np.ndarray, rotation: np.ndarray) -> float:
    """How far (m) a tip pose puts the wrist point outside the reach range (<= 0: inside).

    ``position`` (3,) m and ``rotation`` (3, 3) are the tip's in the world frame.
    """
    wrist = np.asarray(position, dtype=float) + np.asarray(rotation, dtype=float) @ bounds.wrist
    d = float(np.linalg.norm(wrist - bounds.shoulder))
    return max(bounds.low - d, d - bounds.high)


def reach_message(bounds: ReachBounds, position: np.ndarray, rotation: np.ndarray) -> str:
    """Why a tip pose is out of reach, in words, with the distances (mm)."""
    wrist = np.asarray(position, dtype=float) + np.asarray(rotation, dtype=float) @ bounds.wrist
    d = float(np.linalg.norm(wrist - bounds.shoulder))
    side = ("beyond the arm's reach" if d > bounds.high
            else "too close to the arm's shoulder (the arm cannot fold that far)")
    return (f"out of reach: the tip pose is {side}: joint {bounds.wrist_joint} would be "
            f"{d * 1000:.0f} mm from joint {bounds.shoulder_joint}, while every posture within "
            f"the joint limits keeps it {bounds.low * 1000:.0f}-{bounds.high * 1000:.0f} mm away")
