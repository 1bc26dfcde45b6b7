"""bimanual_transport: both hands carry the object they hold, level, to a target.

Hand ports ``first`` and ``second``. The two arms are one cooperative system
(:class:`skills.dual_arm.DualArm`, seed 004 eq. 4-5) and every control period
runs the CoSTP controller of :mod:`skills.cooperative_control` (seed 004 Fig. 2,
eq. 6): relative pose of the hands held first, the absolute pose on a
minimum-jerk path second (seed 000 eq. 4, :class:`PosePath`), the object's tilt
third, joint limits last. The joint velocities are integrated into joint
targets (``q_ref += q̇ dt``; the controller runs on ``q_ref``, the arms' joint
position loops track it), so the same code runs in the belief world and on the
robot.

The absolute frame is the midpoint of the two tips with world-aligned axes at
the start (grasp offsets, :func:`skills.dual_task.grasp_offsets`): the object
rigidly held moves with it, keeping the yaw and level it had. The object's
centre goes over ``target`` (a marker or object; its x, y) at the height it is
carried at, plus ``offset``; the movement time is ``duration`` or what keeps
the path's peak speed (1.875 D / T for a minimum-jerk path) at ``speed``.

Measured each period, from the *measured* joint angles and sensors:

* relative-pose drift from its start value (translation mm, rotation deg);
* object tilt (the absolute frame's up axis against the world's, deg);
* internal force between the hands: each wrist's force (world frame) along the
  hands' axis ``u = (p_1 − p_2)/|p_1 − p_2|``; the common part ``(f_1 + f_2)·u``
  accelerates the object, the opposite part ``|f_1 − f_2|·u / 2`` squeezes or
  stretches it without moving it (the grasp matrix's nullspace for two equal
  contacts).

Obstacles (seed 004 §II-D.3, eq. 15-18; :mod:`skills.deflection`). Every
object the belief holds other than the carried one is an obstacle, and so is
every object vision reports that the belief does not hold (an unforeseen
obstacle: its observation carries its shape and size), from the period it is
first seen: the skill watches the objects every period (:meth:`Skill.see`),
in the prediction (the belief's vision) and on the robot alike. While any is
known, ``bimanual_transport`` deflects the absolute position's reference
around them (:class:`~skills.deflection.Deflector` with ``d_min``, ``d_max``;
its goal moves at most :data:`DEFLECT_SPEED` times ``speed``), and holds the
end until the goal has come back to the path's end. Every carrying skill of
this module records the ``clearance`` signal while obstacles are known: the
least distance (m) between them and the spheres of both arms
(:func:`skills.collision.arm_spheres`) and of the carried object (its believed
shape, :func:`skills.obstacle_clearance.object_spheres`), spheres that contain the
links and the object, so the figure is a lower bound.

Failures name their cause: the target out of reach (one arm's IK at the end
pose, before anything moves), a hand's slip (its tactile reading falls below
``slip_fraction`` of what it was at the start), the relative pose drifting over
``max_drift`` / ``max_drift_angle`` (the arms pull the object apart), the tilt
over ``max_tilt``, or the object ending away from the target (the controller
could not follow: joint limits or velocity scaling). ``success`` otherwise,
with the final object position as seen by vision (a ``position`` signal,
compared with the prediction).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from forethought.architecture.interfaces import (
    ArmCommand,
    ObjectObservation,
    ParamSpec,
    RobotCommand,
    RobotState,
    SignalSpec,
    SkillSpec,
)
from forethought.architecture.interfaces.geometry import quat_to_matrix
from forethought.skills.base import Done, Skill
from forethought.skills.collision import Obstacle, arm_spheres, object_obstacle, world_obstacles
from forethought.skills.context import lookup_target
from forethought.skills.cooperative_control import (
    CooperativeController,
    CooperativeSettings,
    PosePath,
    relative_drift,
)
from forethought.skills.deflection import Deflector
from forethought.skills.dual_arm import CooperativeState, DualArm
from forethought.skills.dual_task import grasp_offsets, tilt
from forethought.skills.kinematics import ArmKinematics, kinematics_for
from forethought.skills.obstacle_clearance import least_clearance, object_spheres

PORTS = ("first", "second")
UP = np.array([0.0, 0.0, 1.0])
#: s the arms hold at the end for the joint loops to settle before the final check.
SETTLE = 0.3
#: m: the object must end this close to its target (else: the controller could not follow).
END_TOLERANCE = 0.01
#: Fraction of the joints' speed limits the controller uses: near a singular posture the
#: nullspace asks some joints for their full speed, which the joint position loops follow
#: with a lag that differs between the arms and shows as relative drift.
VELOCITY_FRACTION = 0.4
#: m/(N s): how fast the hands' relative reference gives way to the internal force
#: (a 1 mm squeeze of the box in a Panda's grasp reads about 15 N: time constant ~0.2 s).
COMPLIANCE = 3e-4
#: 1/s: integrator on the measured relative drift across the hands' axis.
DRIFT_GAIN = 3.0
#: N: internal force left alone (sensor noise, the grasp's own squeeze).
FORCE_DEADBAND = 1.0
#: Ratio of a minimum-jerk path's peak speed to its mean speed.
PEAK_RATIO = 1.875
#: The deflected goal's speed bound (seed 004 eq. 19) as a multiple of the path's peak
#: speed: the goal keeps up with the path and has as much again to go round an obstacle.
DEFLECT_SPEED = 1.0
#: m: the end is held until the deflected goal is this close to the path's end ...
RETURNED = 1e-3
#: s: ... for at most this long beyond the time the goal needs at its speed bound.
RETURN_SLACK = 1.0
def signed_internal_force(f1: np.ndarray, f2: np.ndarray, p1: np.ndarray,
                          p2: np.ndarray) -> float:
    """Internal force (N) between two hands at ``p1``, ``p2`` (3,) m with wrist forces ``f1``,
    ``f2`` (3,) N: ``(f1 − f2)·u / 2`` with ``u`` the unit vector along ``p1 − p2``.

    The wrist force is what the load exerts on the hand (world frame), so a positive
    value pushes the hands apart: the object is squeezed; negative: stretched.
    """
    u = p1 - p2
    n = float(np.linalg.norm(u))
    if n < 1e-9:
        return 0.0
    return float((f1 - f2) @ u) / (2.0 * n)


def path_duration(distance: float, speed: float, least: float) -> float:
    """Movement time (s) of a minimum-jerk path of ``distance`` m with peak speed ``speed`` m/s,
    at least ``least`` s."""
    return max(least, PEAK_RATIO * distance / speed)


CARRY_PARAMS = (
    ParamSpec("object", "object", doc="the object both hands hold"),
    ParamSpec("duration", "float", "s", 1.0, "least movement time (longer when 'speed' "
              "asks for it)", minimum=0.1),
    ParamSpec("speed", "float", "m/s", 0.1, "peak speed of the object on its path "
              "(seed 004's v_max)", minimum=0.001),
    ParamSpec("max_drift", "float", "m", 0.005, "largest drift of the hands' relative "
              "position before the skill fails", minimum=0.0),
    ParamSpec("max_drift_angle", "float", "deg", 2.0, "largest drift of the hands' relative "
              "rotation before the skill fails", minimum=0.0),
    ParamSpec("max_tilt", "float", "deg", 5.0, "largest tilt of the object before the "
              "skill fails", minimum=0.0),
    ParamSpec("slip_fraction", "float", "", 0.3, "a hand slips when its tactile reading "
              "falls below this fraction of its reading at the start", minimum=0.0,
              maximum=1.0),
)

CARRY_SIGNALS = (
    SignalSpec("drift_translation", "recorded", "mm", "largest drift of the hands' relative "
               "position during the movement"),
    SignalSpec("drift_rotation", "recorded", "deg", "largest drift of the hands' relative "
               "rotation during the movement"),
    SignalSpec("tilt", "recorded", "deg", "largest tilt of the object during the movement"),
    SignalSpec("internal_force", "recorded", "N", "largest internal force between the "
               "hands (wrist forces along the hands' axis)"),
    SignalSpec("object_position", "position", "m", "the object's position seen by vision "
               "at the end"),
    SignalSpec("clearance", "recorded", "m", "least distance between the obstacles known "
               "(believed or seen) and the spheres of both arms and the object, while any "
               "is known"),
)

DEFLECT_PARAMS = (
    ParamSpec("d_min", "float", "m", 0.2, "distance from an obstacle at which its deflection "
              "has fully taken over (seed 004 eq. 16)", minimum=0.0),
    ParamSpec("d_max", "float", "m", 0.4, "distance from an obstacle at which the deflection "
              "starts (seed 004 eq. 16, 18)", minimum=0.001),
)


class CarryBoth(Skill):
    """What the two-hand carrying skills share: the cooperative loop and its watch."""

    watches_objects = True
    #: Whether the skill deflects its path around obstacles (``d_min``, ``d_max`` params).
    deflects = False

    def _goal(self, p_obj: np.ndarray) -> np.ndarray:
        """Where the object's centre (3,) m should end, from where it is now (``p_obj``)."""
        raise NotImplementedError

    def on_start(self, state: RobotState) -> None:
        ctx, p = self.ctx, self.params
        self.arms = [ctx.arm_of(port) for port in PORTS]
        kins = ctx.kinematics or {}
        built: dict[str, ArmKinematics] | None = None
        pair: list[ArmKinematics] = []
        for arm in self.arms:
            kin = kins.get(arm)
            if not isinstance(kin, ArmKinematics):
                built = built or kinematics_for(ctx.embodiment)
                kin = built[arm]
            pair.append(kin)
        self.kins = pair
        self.dual = DualArm(pair[0], pair[1])
        self.q_ref = self._q(state)
        # Absolute frame: the tips' midpoint, world-aligned axes (the object keeps its yaw).
        # The tips of two hands facing each other are turned by about pi: the offsets go on
        # before the first cooperative state (whose halfway rotation is undefined there).
        (p1, r1), (p2, r2) = (k.fk(q) for k, q in zip(pair, self.dual.split(self.q_ref),
                                                        strict=True))
        self.dual.set_offsets(grasp_offsets(((p1, r1), (p2, r2)),
                                            (0.5 * (p1 + p2), np.eye(3))))
        st = self.dual.state(self.q_ref)
        self.p_r0, self.r_r0 = st.p_r.copy(), st.r_r.copy()
        held = ctx.world.object(p.object)
        self.grip_offset = np.asarray(held.pose.position, dtype=float) - st.p_a
        self.error: str | None = None
        goal_obj = self._goal(np.asarray(held.pose.position, dtype=float))
        p_end = goal_obj - self.grip_offset
        self.path = PosePath(st.p_a, st.r_a, p_end, st.r_a,
                             path_duration(float(np.linalg.norm(p_end - st.p_a)), p.speed,
                                           p.duration))
        self.goal_obj = goal_obj
        self.error = self._reachable(p_end)
        self.ctl = CooperativeController(self.dual, CooperativeSettings(
            velocity_fraction=VELOCITY_FRACTION))
        self.ctl.start(self.q_ref)
        self.t = 0.0
        self.t_path = 0.0  # s: when the current path started
        self.tactile0 = {port: self._tactile(state, arm)
                         for port, arm in zip(PORTS, self.arms, strict=True)}
        self.drift_t = self.drift_r = self.tilt = self.force = 0.0
        self.shift = 0.0
        self.seen: dict[str, ObjectObservation] = {}
        self._start_obstacles(state)

    def _q(self, state: RobotState) -> np.ndarray:
        return np.concatenate([np.asarray(state.arms[a].q, dtype=float) for a in self.arms])

    @staticmethod
    def _tactile(state: RobotState, arm: str) -> float:
        g = state.grippers.get(arm)
        return float(np.mean(g.tactile)) if g is not None and g.tactile else 0.0

    def _reachable(self, p_end: np.ndarray) -> str | None:
        """None when each hand reaches its pose with the object at the end; else why not."""
        shift = p_end - self.dual.state(self.q_ref).p_a
        for i, (kin, q) in enumerate(zip(self.kins, self.dual.split(self.q_ref), strict=True)):
            # Tip pose at the end: the hand frame without its offset, shifted with the object.
            tip_p, tip_r = kin.fk(q)
            res = kin.ik_dls(q, tip_p + shift, tip_r, max_iterations=200)
            if res.position_error > 2e-3 or res.rotation_error > 2e-2:
                return (f"unreachable target: the {PORTS[i]} hand (arm '{self.arms[i]}') does "
                        f"not reach {np.round(tip_p + shift, 3).tolist()} m with the object "
                        f"at {np.round(self.goal_obj, 3).tolist()} m (IK error "
                        f"{res.position_error * 1e3:.1f} mm, {np.degrees(res.rotation_error):.1f}"
                        f" deg)")
        return None

    def _start_obstacles(self, state: RobotState) -> None:
        """The obstacles the belief holds, the spheres for the clearance, the deflector."""
        ctx, p = self.ctx, self.params
        self.obstacles: dict[str, Obstacle] = {}
        for ob in world_obstacles(ctx.world, exclude=[p.object]):
            self.obstacles[ob.name.removeprefix("object '").removesuffix("'")] = ob
        self.spheres = [arm_spheres(ctx.embodiment, a) for a in self.arms]
        held = ctx.world.object(p.object)
        self.obj_local, self.obj_radii = object_spheres(held.shape, held.size)
        # The object's rotation relative to the absolute frame (rigidly held).
        st = self.dual.state(self.q_ref)
        self.obj_rot = st.r_a.T @ quat_to_matrix(held.pose.orientation)
        self.clearance = float("inf")
        self.nearest = ""
        self.deflector: Deflector | None = None
        self._returned: float | None = None  # s: when the deflected goal came back
        if self.deflects and self.obstacles:
            self._attach_deflector(self.path.p0)

    def _attach_deflector(self, p_now: np.ndarray) -> None:
        """Deflect from now on, starting at the reference position ``p_now`` (3,) m."""
        p = self.params
        if not p.d_min < p.d_max:
            self.error = (f"d_min: expected less than d_max, got d_min {p.d_min} m, d_max "
                          f"{p.d_max} m")
            return
        self.deflector = Deflector(d_min=p.d_min, d_max=p.d_max,
                                   max_speed=DEFLECT_SPEED * p.speed,
                                   obstacles=list(self.obstacles.values()))
        self.ctl.deflector = self.deflector
        # Restart the controller's reference there (it holds the relative pose of q_ref).
        self.ctl.start(self.q_ref, p_start=p_now)

    def see(self, objects: Mapping[str, ObjectObservation]) -> None:
        self.seen = dict(objects)
        for name, obs in objects.items():
            if obs.shape is None or obs.size is None or not obs.visible or obs.pose is None \
                    or name in self.obstacles or name == self.params.object:
                continue
            # Seen, not believed: an unforeseen obstacle, from this period on.
            ob = object_obstacle(name, obs.shape, obs.size, obs.pose.position,
                                 obs.pose.orientation)
            self.obstacles[name] = ob
            if self.deflector is not None:
                self.deflector.add(ob)
            elif self.deflects and hasattr(self, "ctl"):
                self._attach_deflector(self.path.sample(self.t - self.t_path).p)

    def _measure_clearance(self, q: np.ndarray, st: CooperativeState) -> None:
        """Least distance of both arms and the object from the known obstacles (signal)."""
        if not self.obstacles:
            return
        centers = [sph.centers(qi) for sph, qi in zip(self.spheres, self.dual.split(q),
                                                        strict=True)]
        radii = [sph.radii for sph in self.spheres]
        rot = st.r_a @ self.obj_rot
        centers.append(st.p_a + self.grip_offset + self.obj_local @ rot.T)
        radii.append(self.obj_radii)
        d, name = least_clearance(np.vstack(centers), np.concatenate(radii), self.obstacles)
        if d < self.clearance:
            self.clearance, self.nearest = d, name

    def _watch(self, state: RobotState) -> str | None:
        """Update the measured figures; a failure message when a bound is crossed."""
        p = self.params
        q = self._q(state)
        st = self.dual.state(q)
        self._measure_clearance(q, st)
        d_t, d_r = relative_drift(self.p_r0, self.r_r0, st)
        self.drift_t, self.drift_r = max(self.drift_t, d_t), max(self.drift_r, d_r)
        self.tilt = max(self.tilt, tilt(st.r_a, UP, UP)[1])
        f = [np.asarray(state.arms[a].wrist_wrench[:3], dtype=float) for a in self.arms]
        tips = self._tips(st.p1, st.r1, st.p2, st.r2)
        squeeze = signed_internal_force(f[0], f[1], tips[0], tips[1])
        self.force = max(self.force, abs(squeeze))
        self._comply(squeeze, tips, st)
        for port, arm in zip(PORTS, self.arms, strict=True):
            now, then = self._tactile(state, arm), self.tactile0[port]
            if then > 0.0 and now < p.slip_fraction * then:
                return (f"slip of the {port} hand (arm '{arm}'): its tactile reading fell "
                        f"from {then:.2f} N to {now:.2f} N")
        if d_t > p.max_drift or d_r > np.radians(p.max_drift_angle):
            return (f"relative-pose drift over bound: the hands moved {d_t * 1e3:.1f} mm and "
                    f"{np.degrees(d_r):.2f} deg from their grasp (bounds {p.max_drift * 1e3:.1f}"
                    f" mm, {p.max_drift_angle:.1f} deg)")
        if self.tilt > np.radians(p.max_tilt):
            return (f"object tilted {np.degrees(self.tilt):.1f} deg (bound {p.max_tilt:.1f} "
                    "deg)")
        return None

    def _tips(self, p1: np.ndarray, r1: np.ndarray, p2: np.ndarray,
              r2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tips' positions (3,) m from the offset frames (which coincide on the object)."""
        out = []
        for (g_p, g_r), p, r in zip(self.dual.offsets, (p1, p2), (r1, r2), strict=True):
            out.append(p - (r @ g_r.T) @ g_p)
        return out[0], out[1]

    def _comply(self, squeeze: float, tips: tuple[np.ndarray, np.ndarray],
                st: CooperativeState) -> None:
        """Correct the held relative position for what the arms' joint loops do.

        The controller runs on the joint targets, whose relative pose it holds
        exactly; the arms' position loops track the targets with lags that differ
        between the arms, so the *measured* relative pose drifts, and a stiff
        two-hand grasp turns a millimetre of that into tens of newtons on the
        object. Two outer loops move the controller's relative reference:

        * across the hands' axis, an integrator on the measured drift
          (``DRIFT_GAIN`` 1/s): the hands keep their grasp on the object;
        * along the axis, an admittance: the reference gives way to the
          internal force at ``COMPLIANCE`` m/(N s) beyond ``FORCE_DEADBAND``.

        The axial shift is bounded by ``max_drift``.
        """
        u = tips[0] - tips[1]
        n = float(np.linalg.norm(u))
        if n < 1e-9:
            return
        u /= n
        dt = self.ctx.control_dt
        r2t = st.r2.T
        # Measured drift in world axes, less its part along the axis (the admittance's).
        drift = st.r2 @ (st.p_r - self.p_r0) - u * self.shift
        across = drift - u * float(drift @ u)
        correction = -DRIFT_GAIN * dt * across
        if abs(squeeze) > FORCE_DEADBAND:
            step = COMPLIANCE * (squeeze - np.sign(squeeze) * FORCE_DEADBAND) * dt
            bound = self.params.max_drift
            shifted = min(max(self.shift + step, -bound), bound)
            correction = correction + u * (shifted - self.shift)
            self.shift = shifted
        self.ctl.shift_relative(r2t @ correction)

    def _command(self, dt: float) -> RobotCommand:
        qdot = self.ctl.step(self.q_ref, self.path.sample(self.t - self.t_path + dt), dt)
        self.q_ref = np.clip(self.q_ref + qdot * dt, self.dual.lower, self.dual.upper)
        q1, q2 = self.dual.split(self.q_ref)
        d1, d2 = self.dual.split(qdot)
        return RobotCommand(arms={self.arms[0]: ArmCommand(q=q1.copy(), dq=d1.copy()),
                                  self.arms[1]: ArmCommand(q=q2.copy(), dq=d2.copy())})

    def _finished(self, state: RobotState) -> bool:
        """True once the path and the settling time are over (overridden by a place), and a
        deflected goal is back at the path's end (or could not come back in time)."""
        late = self.t - self.t_path - self.path.duration
        if late < SETTLE:
            return False
        d = self.deflector
        if d is None or d.current_goal is None:
            return True
        gap = float(np.linalg.norm(d.current_goal - self.path.p1))
        if gap <= RETURNED:
            if self._returned is None:
                self._returned = self.t
            return self.t - self._returned >= SETTLE
        return late >= SETTLE + d.d_max / d.max_speed + RETURN_SLACK

    def _end(self, state: RobotState) -> Done:
        obs = self.seen.get(self.params.object)
        where = np.asarray(obs.pose.position, dtype=float) if obs is not None and \
            obs.visible and obs.pose is not None else None
        st = self.dual.state(self._q(state))
        p_obj = st.p_a + self.grip_offset
        off = float(np.linalg.norm(p_obj - self.goal_obj))
        if off > END_TOLERANCE:
            return Done("failure", f"{self.ctx.path}: {self.spec.name}: the object ended "
                                   f"{off * 1e3:.0f} mm from its target "
                                   f"{np.round(self.goal_obj, 3).tolist()} m: the arms could "
                                   f"not follow the path (joint limits or speed)")
        seen = "" if where is None else f", seen at {np.round(where, 3).tolist()} m"
        if self.obstacles and np.isfinite(self.clearance):
            seen += (f"; least clearance {self.clearance * 100:.1f} cm (from "
                     f"'{self.nearest}')")
        return Done("success", f"carried to {np.round(p_obj, 3).tolist()} m{seen}; drift "
                               f"{self.drift_t * 1e3:.2f} mm / {np.degrees(self.drift_r):.2f} "
                               f"deg, tilt {np.degrees(self.tilt):.2f} deg, internal force "
                               f"{self.force:.2f} N")

    def step(self, state: RobotState) -> RobotCommand | Done:
        if self.error is not None:
            return Done("failure", f"{self.ctx.path}: {self.spec.name}: {self.error}")
        why = self._watch(state)
        if why is not None:
            return Done("failure", f"{self.ctx.path}: {self.spec.name}: {why}")
        if self._finished(state):
            return self._end(state)
        dt = self.ctx.control_dt
        cmd = self._command(dt)
        self.t += dt
        return cmd

    def on_halt(self) -> RobotCommand | None:
        q1, q2 = self.dual.split(self.q_ref)
        return RobotCommand(arms={self.arms[0]: ArmCommand(q=q1.copy(), dq=np.zeros_like(q1)),
                                  self.arms[1]: ArmCommand(q=q2.copy(), dq=np.zeros_like(q2))})

    def signals(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if not hasattr(self, "dual"):
            return out
        out.update(drift_translation=self.drift_t * 1e3, drift_rotation=float(
            np.degrees(self.drift_r)), tilt=float(np.degrees(self.tilt)),
            internal_force=self.force)
        if self.obstacles and np.isfinite(self.clearance):
            out["clearance"] = self.clearance
        obs = self.seen.get(self.params.object)
        if obs is not None and obs.visible and obs.pose is not None:
            out["object_position"] = [float(v) for v in obs.pose.position]
        return out


class BimanualTransport(CarryBoth):
    """Carry an object held by two hands, level, to a target (see module docstring)."""

    spec = SkillSpec(
        name="bimanual_transport",
        doc="both hands carry the object they hold level to a target, in the cooperative "
            "dual-task space (relative pose first, absolute pose second, tilt, joint limits)",
        params=(
            ParamSpec("target", "target", doc="marker or object the object's centre goes over "
                      "(its x and y; the height is the carrying height)"),
            ParamSpec("offset", "vec3", "m", (0.0, 0.0, 0.0), "added to the target position"),
            *CARRY_PARAMS,
            *DEFLECT_PARAMS,
        ),
        hands=PORTS,
        signals=CARRY_SIGNALS,
        needs=frozenset({"arms>=2", "wrist_wrench"}),
        timeout=30.0,
    )

    deflects = True

    def _goal(self, p_obj: np.ndarray) -> np.ndarray:
        target, _, _ = lookup_target(self.ctx.world, self.params.target)
        return np.array([target[0], target[1], p_obj[2]]) + np.asarray(self.params.offset,
                                                                         dtype=float)
