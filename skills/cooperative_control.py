"""Cooperative bimanual transport: CoSTP control in the dual-task space (seed 004 Fig. 2, eq. 6).

Seed 004 (004_21fd4cf6308f1d5e.txt, §II-B, Fig. 2, eq. 6a-6b) controls two arms
holding one object with four tasks in strict priority, each in the nullspace of
those above it (:mod:`skills.task_priority`):

1. **relative pose** (6 rows): hold the hands' relative pose at its value at the
   start (``x_{r,0}`` of eq. 6b), ``ẋ_r = K_r e_r``;
2. **absolute pose**: follow the reference ``x_a(t)`` of a minimum-jerk path
   (:class:`~skills.pose_path.PosePath`, seed 000 eq. 4), deflected
   around obstacles (:mod:`skills.deflection`, eq. 15-19), with feed-forward:
   ``ẋ_a = ẋ_ref + K_a e_a``;
3. **object tilt** (2 rows, set-based): the object's up axis stays within a cone
   about the world's up; active once the tilt exceeds ``tilt_on`` and until it is
   back below ``tilt_off``, then driven to level, ``ẏ = −K_t y``;
4. **joint limits** (set-based): a row for each joint within ``joint_margin`` of
   a limit (:func:`skills.task_priority.joint_limit_task`).

Absolute rows. Seed 004's Fig. 2 and eq. 20-21 control the absolute *position*;
the issue asks for the absolute pose. With all six absolute rows the tilt task
would be void: its Jacobian is a combination of the absolute angular rows, so
the projection onto their nullspace removes it entirely. The default here,
``"position_yaw"``, therefore controls the absolute position and the rotation
about the world's up (4 rows) at level 2 and leaves the remaining two
orientation freedoms, the tilt, to level 3 as a set; ``"pose"`` (6 rows, the tilt
task then only acts where level 2 is singular) and ``"position"`` (3 rows, the
paper's) are available.

The levels are stacked and solved at once where none needs damping
(:meth:`skills.task_priority.TaskPriority.solve_stacked`). With a deflector, the
deflected goal is kept within the arms' reach (``reach_margin``; seed 004 has no such
bound: a deflection along the hands' axis can stretch one arm out and fold the other).

Gains are in 1/s; a discrete controller with period ``dt`` needs ``gain · dt < 1``
(checked). The joint velocity is finally scaled uniformly into the joints'
velocity limits (:func:`skills.task_priority.scale_to_limits`), which keeps the
priorities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin

from forethought.skills.deflection import Deflector, Vec
from forethought.skills.dual_arm import CooperativeState, DualArm
from forethought.skills.dual_task import tilt_basis
from forethought.skills.pose_path import PosePath, Reference
from forethought.skills.task_priority import (
    Damping,
    TaskPriority,
    scale_to_limits,
)

# PosePath and Reference live in skills.pose_path; imported from here too (the skills' way).
__all__ = ["AbsoluteRows", "CooperativeController", "CooperativeSettings", "PosePath",
           "Reference", "relative_drift"]

AbsoluteRows = Literal["pose", "position_yaw", "position"]


@dataclass(frozen=True)
class CooperativeSettings:
    """Gains (1/s), activation sets and options of :class:`CooperativeController`.

    Attributes
    ----------
    relative_gain, absolute_gain, tilt_gain, joint_limit_gain : float, 1/s
        Seed 004 §III uses 2 (relative), 0.5 (tilt), 0.25 (joint limits) at 1 kHz
        with its own error scaling; these defaults are for periods up to 1/30 s.
    absolute_rows : {"position_yaw", "pose", "position"}
        See module docstring.
    tilt_on, tilt_off : float, rad
        The tilt task enters above ``tilt_on`` and leaves below ``tilt_off``.
    object_axis, world_up : (3,) ndarray
        The object's axis (absolute frame) that should point along ``world_up``.
    joint_margin : float
        Width of the joint-limit band, as a fraction of each joint's range.
    joint_limits : bool
        False leaves level 4 out (for comparisons: what the motion alone does).
    joint_limit_rate : float, rad/s
        Largest speed the joint-limit level asks of a joint on its way out of the
        band: a joint deep in its band at the start (a grasp posture near a limit)
        would otherwise swing the arm through the nullspace at the joint's speed
        limit, which a joint position loop follows with a lag that shows as drift.
    velocity_fraction : float
        The joint velocities are scaled into this fraction of the arms' limits.
    scale_rise : float, 1/s
        Fastest rate at which that uniform factor may grow back toward 1 (it drops at
        once, as the limits require). A lowest-priority row in near-conflict with the
        higher levels (a joint-limit row whose projected Jacobian has a small singular
        value) asks for joint speeds of order ``rate/σ``, so the factor follows ``σ`` and
        can jump from 0.25 to 1 and back within three periods; the object's speed jumps
        with it, and the arms' joint loops, lagging differently, squeeze the object
        between the hands (12.0 N in ``unforeseen_obstacle`` seed 9, 5.6 N with the rise
        bounded).
    reach_margin : float, m
        The deflected goal (with a deflector) is kept so that each arm's wrist stays this
        far inside its reach (see ``CooperativeController._within_reach``).
    damping : Damping
    scheme : {"recursive", "projected"}
    """

    relative_gain: float = 10.0
    absolute_gain: float = 5.0
    tilt_gain: float = 5.0
    joint_limit_gain: float = 2.0
    absolute_rows: AbsoluteRows = "position_yaw"
    tilt_on: float = float(np.radians(0.5))
    tilt_off: float = float(np.radians(0.2))
    object_axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    world_up: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    joint_margin: float = 0.1
    joint_limits: bool = True
    joint_limit_rate: float = 0.2
    velocity_fraction: float = 1.0
    scale_rise: float = 2.0
    reach_margin: float = 0.05
    damping: Damping = field(default_factory=Damping)
    scheme: Literal["recursive", "projected"] = "recursive"

    def __post_init__(self) -> None:
        if self.absolute_rows not in ("pose", "position_yaw", "position"):
            raise ValueError(f"absolute_rows: expected 'pose', 'position_yaw' or 'position', "
                             f"got {self.absolute_rows!r}")
        if not 0.0 <= self.tilt_off <= self.tilt_on:
            raise ValueError(f"tilt_off, tilt_on: expected 0 <= tilt_off <= tilt_on, got "
                             f"{self.tilt_off}, {self.tilt_on}")
        if not self.joint_limit_rate > 0.0:
            raise ValueError(f"joint_limit_rate: expected > 0 rad/s, got {self.joint_limit_rate}")
        if not 0.0 < self.velocity_fraction <= 1.0:
            raise ValueError(f"velocity_fraction: expected in (0, 1], got "
                             f"{self.velocity_fraction}")
        if not self.scale_rise > 0.0:
            raise ValueError(f"scale_rise: expected > 0 1/s, got {self.scale_rise}")
        if not self.reach_margin >= 0.0:
            raise ValueError(f"reach_margin: expected >= 0 m, got {self.reach_margin}")
        if not 0.0 <= self.joint_margin < 0.5:
            raise ValueError(f"joint_margin: expected a fraction in [0, 0.5), got "
                             f"{self.joint_margin}")
        for name in ("object_axis", "world_up"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.isclose(np.linalg.norm(v), 1.0):
                raise ValueError(f"{name}: expected a unit (3,) vector, got {v}")
            object.__setattr__(self, name, v)


class CooperativeController:
    """The CoSTP controller of seed 004 Fig. 2 for a :class:`~skills.dual_arm.DualArm`.

    Call :meth:`start` at the grasp (it fixes the relative pose to hold), then
    :meth:`step` once per control period with the reference of that instant
    (for example ``PosePath.sample(t)``). After each step,
    ``last_state`` is the :class:`CooperativeState` it used and ``tilt_active``,
    ``limit_joints``, ``resolved`` (a set task entered during the step, which was
    then solved again), ``scale`` and ``reach_scale`` (the share of the deflection
    kept by the reach bound) tell what the set-based tasks, the velocity scaling and
    the reach bound did.
    """

    def __init__(self, dual: DualArm, settings: CooperativeSettings | None = None,
                 deflector: Deflector | None = None) -> None:
        self.dual = dual
        self.settings = settings or CooperativeSettings()
        self.deflector = deflector
        self.solver = TaskPriority(dual.n, self.settings.damping, self.settings.scheme)
        s = self.settings
        self._margin = s.joint_margin * (dual.upper - dual.lower)
        self._lo = dual.lower + self._margin
        self._hi = dual.upper - self._margin
        self._velocity_limits = s.velocity_fraction * dual.velocity_limits
        self._top_gain = max(s.relative_gain, s.absolute_gain, s.tilt_gain, s.joint_limit_gain)
        # The reach of each arm, with its elbow outside the joint-limit band (_within_reach).
        # An arm whose chain is too short for that model (under 5 joints) is not bounded.
        reach: list[tuple[int, int, float, float] | None] = []
        for i, e in enumerate((dual.elbow_index(0), dual.elbow_index(1))):
            try:
                reach.append(dual.reach_chain(i, (float(self._lo[e]), float(self._hi[e]))))
            except ValueError:
                reach.append(None)
        self._reach = tuple(reach)
        # Shoulders that the first joint does not move (Panda, iiwa) are read once.
        self._shoulders = tuple(None if r is None else dual.fixed_joint_position(i, r[0])
                                for i, r in enumerate(self._reach))
        # Levels 1-3 as one stack of rows (DualArm.task_rows): the relative twist (6, in
        # world axes), the absolute linear velocity (3), the absolute angular rows (up for
        # "position_yaw", all three for "pose", none for "position") and the two tilt rows,
        # filled per step.
        ang = {"pose": np.eye(3), "position_yaw": s.world_up[None, :],
               "position": np.zeros((0, 3))}[s.absolute_rows]
        # The angular rows as floats, the two tilt rows appended per step.
        self._angular_rows: list[tuple[float, ...]] = [tuple(r) for r in ang.tolist()]
        self._n_abs = 3 + ang.shape[0]
        # All task velocities as one product: xdot = gains . z with the errors and the
        # feed-forward z = (R_2 (p_r0 - p_r), R_2 log(R_r0 R_r^T), log(R_ref R_a^T), w_ref,
        # p_n - p_a, y, v_n) (20,; the last 8 built from floats): K_r e_r (6, world axes),
        # v_n + K_a e_p (3), K (w_ref + K_a e_w) (k), -K_t y (2).
        k = ang.shape[0]
        gains = np.zeros((8 + self._n_abs, 20))
        gains[0:6, 0:6] = s.relative_gain * np.eye(6)
        gains[6:9, 12:15] = s.absolute_gain * np.eye(3)
        gains[6:9, 17:20] = np.eye(3)
        gains[9:9 + k, 6:9] = s.absolute_gain * ang
        gains[9:9 + k, 9:12] = ang
        gains[9 + k:, 15:17] = -s.tilt_gain * np.eye(2)
        self._gains = gains
        self._relative: tuple[np.ndarray, np.ndarray] | None = None
        self._tilt_basis = tilt_basis(s.world_up)
        self._tilt_floats = (*self._tilt_basis.tolist(), s.world_up.tolist())
        self._tilt_on_sq = float(np.sin(s.tilt_on)) ** 2
        self._cos_on, self._cos_off = math.cos(s.tilt_on), math.cos(s.tilt_off)
        self._bands = tuple(zip(self._lo.tolist(), self._hi.tolist(), strict=True))
        self._eye = np.eye(dual.n)
        self._nominal_prev: Vec = (0.0, 0.0, 0.0)
        self._goal_prev: Vec = (0.0, 0.0, 0.0)
        self._dt = 0.0  # the last period checked (_check_period)
        self.tilt_active = False
        self.limit_joints = 0
        self.resolved = False
        self.scale = 1.0
        self.reach_scale = 1.0
        self.last_state: CooperativeState | None = None

    def start(self, q: np.ndarray, p_start: np.ndarray | None = None) -> None:
        """Hold the relative pose at joint angles ``q`` (n,) rad from now on.

        ``p_start`` (3,) m is where the absolute reference starts (default: the
        absolute position at ``q``); the deflection's goal starts there.
        """
        state = self.dual.state(np.asarray(q, dtype=float))
        self._relative = (state.p_r.copy(), state.r_r.copy())
        p0 = state.p_a if p_start is None else np.asarray(p_start, dtype=float)
        x, y, z = p0.tolist()
        self._nominal_prev = self._goal_prev = (x, y, z)
        self.tilt_active = False
        self.scale = 1.0
        if self.deflector is not None:
            self.deflector.reset(p0)

    def shift_relative(self, dp: np.ndarray) -> None:
        """Move the held relative position by ``dp`` (3,) m, in hand 2's (offset) frame axes.

        For a compliance loop around the controller: a grasp that squeezes the
        object (the arms' position loops track the two hands slightly apart) is
        relieved by letting the relative reference give way to the force.
        """
        if self._relative is None:
            raise RuntimeError("CooperativeController.shift_relative: call start(q) first")
        self._relative = (self._relative[0] + np.asarray(dp, dtype=float), self._relative[1])

    def _within_reach(self, st: CooperativeState, p_n: Vec, goal: Vec) -> Vec:
        """The deflected ``goal`` (3 floats, m), moved back into the arms' reach (seed 004 has
        no such bound; without it a deflection along the hands' axis stretches one arm out
        and folds the other, and the object tilts once the stretched arm has no
        freedom left for the tilt level).

        The hands move with the object, so at an absolute position ``x`` arm i's wrist
        is at ``w_i + x − p_a``; its distance from the shoulder ``s_i`` must stay in
        ``[near_i + m, far_i − m]`` (:func:`skills.dual_arm.reach_chain` over the elbow's
        range outside its joint-limit band; ``m`` = ``reach_margin``): ``x`` in a shell
        about ``c_i = s_i − w_i + p_a``. Where the nominal ``p_n`` is outside a shell
        already, that shell is widened to ``p_n``: the bound never moves the nominal.
        The goal is projected onto the shells' intersection by alternating radial
        projections; ``reach_scale`` is the deflection kept, ``|x − p_n| / |goal − p_n|``.
        In floats: a handful of 3-vectors, where numpy's calls would cost more.
        """
        if goal == p_n:
            self.reach_scale = 1.0
            return goal
        pa = st.p_a.tolist()
        margin = self.settings.reach_margin
        shells = []
        for i, chain in enumerate(self._reach):
            if chain is None:
                continue
            shoulder, wrist, near, far = chain
            s = self._shoulders[i] or self.dual.joint_position(i, shoulder)
            w = self.dual.joint_position(i, wrist)
            c = (s[0] - w[0] + pa[0], s[1] - w[1] + pa[1], s[2] - w[2] + pa[2])
            dn = math.dist(p_n, c)
            shells.append((c, min(near + margin, dn), max(far - margin, dn)))
        x = goal
        moved = False
        for _ in range(8):  # alternating radial projections onto the shells
            again = False
            for c, inner, outer in shells:
                r = math.dist(x, c)
                if r > outer or r < inner:
                    f = (outer if r > outer else inner) / r
                    x = (c[0] + (x[0] - c[0]) * f, c[1] + (x[1] - c[1]) * f,
                         c[2] + (x[2] - c[2]) * f)
                    again = moved = True
            if not again:
                break
        if not moved:
            self.reach_scale = 1.0
            return goal
        self.reach_scale = math.dist(x, p_n) / math.dist(goal, p_n)
        return x

    def _check_period(self, dt: float) -> None:
        top = self._top_gain
        if not 0.0 < top * dt < 1.0:
            raise ValueError(f"dt: expected 0 < max gain * dt < 1, got {top} * {dt}")

    def step(self, q: np.ndarray, ref: Reference, dt: float) -> np.ndarray:
        """Joint velocities (n,) rad/s at joint angles ``q`` (n,) rad toward reference ``ref``.

        ``dt`` (s) is the control period. With a deflector, the reference position
        is the nominal ``p_n`` of seed 004 eq. 15-19: the controller remembers the
        last one for the motion direction of eq. 18 and follows the rate-limited goal.

        Levels 1-3 (and 4 when a joint is in its band) are stacked into one Jacobian
        and one velocity and solved by :meth:`TaskPriority.solve_stacked`; a step is
        then about a hundred small-array operations (``.dot``, not ``@``: numpy's matmul
        ufunc costs 2.5 times the method on these sizes).
        """
        if self._relative is None:
            raise RuntimeError("CooperativeController.step: call start(q) first")
        if dt != self._dt:  # checked once per period value, not every step
            self._check_period(dt)
            self._dt = dt
        s = self.settings
        q = np.asarray(q, dtype=float)
        st = self.dual.state(q)
        self.last_state = st
        # 2. absolute pose along the (deflected) reference. In Python floats: on 3-vectors a
        # handful of products costs less than the numpy calls would.
        ax, ay, az = st.p_a.tolist()
        nx, ny, nz = ref.p.tolist()
        if self.deflector is not None:
            nominal = (nx, ny, nz)
            goal = self._within_reach(st, nominal, self.deflector.goal_f(
                (ax, ay, az), nominal, self._nominal_prev, dt))
            self._nominal_prev = nominal
            gx, gy, gz = self._goal_prev
            self._goal_prev = goal
            nx, ny, nz = goal
            vx, vy, vz = (nx - gx) / dt, (ny - gy) / dt, (nz - gz) / dt
        else:
            vx, vy, vz = ref.v.tolist()
        # 3. tilt of the object's up axis: a set (cone) with hysteresis (angle > tilt_on,
        # as cos(angle) < cos(tilt_on)). Its rows -E [l_z]x J_w (tilt_jacobian) are the
        # last two angular rows of the stack.
        lx, ly, lz = st.r_a.dot(s.object_axis).tolist()
        (a1, a2, a3), (b1, b2, b3), (u1, u2, u3) = self._tilt_floats
        y1, y2 = a1 * lx + a2 * ly + a3 * lz, b1 * lx + b2 * ly + b3 * lz
        cos_tilt = u1 * lx + u2 * ly + u3 * lz
        self.tilt_active = cos_tilt < (self._cos_off if self.tilt_active else self._cos_on)
        # rows -e_i^T [l_z]x = (l_z x e_i)^T
        jac = self.dual.task_rows(st, [*self._angular_rows,
                                       (ly * a3 - lz * a2, lz * a1 - lx * a3, lx * a2 - ly * a1),
                                       (ly * b3 - lz * b2, lz * b1 - lx * b3, lx * b2 - ly * b1)])
        # Task velocities (see __init__): 1. the relative pose held at its start (seed 004
        # eq. 6b); 2. the absolute pose's feed-forward and error; 3. the tilt.
        # Level 1's rows are in world axes (task_rows), so is its error: R_2 (p_r0 - p_r) =
        # R_2 p_r0 - d and R_2 log(R_r0 R_r^T) = log(R_2 R_r0 R_1^T).
        p_r0, r_r0 = self._relative
        r2 = st.r2
        xdot = self._gains.dot(np.concatenate((
            r2.dot(p_r0) - st.d, pin.log3(r2.dot(r_r0).dot(st.r1.T)),
            pin.log3(ref.r.dot(st.r_a.T)), ref.w,
            (nx - ax, ny - ay, nz - az, y1, y2, vx, vy, vz))))
        top = 6 + self._n_abs  # rows of levels 1 and 2
        # 4. joint limits: rows only for joints in the band near a limit
        # (skills.task_priority.joint_limit_task), their speed bounded. In floats: a loop over
        # the joints costs less than the half-dozen numpy calls of the masks.
        limits: tuple[np.ndarray, np.ndarray] | None = None
        ql: list[float] = q.tolist()
        if s.joint_limits:
            outside = [i for i, (x, (lo, hi)) in enumerate(zip(ql, self._bands, strict=True))
                       if x < lo or x > hi]
            if outside:
                gain, bound = s.joint_limit_gain, s.joint_limit_rate
                rate = []
                for i in outside:
                    x = ql[i]
                    lo, hi = self._bands[i]
                    r = gain * ((lo if x < lo else hi) - x)
                    rate.append(-bound if r < -bound else (bound if r > bound else r))
                limits = (self._eye[outside], np.array(rate))
        qdot = self._solve(jac, xdot, top, limits)
        # Set-based activation (seed 004 §II-B, conditions (b), (c)): a set task that is
        # inactive but would leave its set during this step enters the hierarchy, and the
        # step is solved again: the tilt is driven back toward level, a joint that would
        # cross into its limit band is held where it is.
        again = False
        if not self.tilt_active:
            z1, z2 = jac[top:].dot(qdot).tolist()
            z1, z2 = y1 + z1 * dt, y2 + z2 * dt
            if z1 * z1 + z2 * z2 > self._tilt_on_sq:
                self.tilt_active = again = True
        if s.joint_limits:
            # joints inside the band before the step that would leave it
            crossing = [i for i, (x, v, (lo, hi)) in enumerate(zip(ql, qdot.tolist(),
                                                                    self._bands, strict=True))
                        if lo <= x <= hi and not lo <= x + v * dt <= hi]
            if crossing:
                again = True
                rows = self._eye[crossing]
                hold = np.zeros(len(crossing))
                limits = ((rows, hold) if limits is None else
                          (np.concatenate((limits[0], rows)), np.concatenate((limits[1], hold))))
        if again:
            qdot = self._solve(jac, xdot, top, limits)
        self.resolved = again
        self.limit_joints = 0 if limits is None else limits[0].shape[0]
        # Uniform velocity scaling (keeps the priorities), its factor recovering at most at
        # scale_rise: see CooperativeSettings.scale_rise.
        qdot, scale = scale_to_limits(qdot, self._velocity_limits)
        allowed = self.scale + s.scale_rise * dt
        if scale > allowed:
            qdot *= allowed / scale
            scale = allowed
        self.scale = scale
        return qdot

    def _solve(self, jac: np.ndarray, xdot: np.ndarray, top: int,
               limits: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
        """The four levels: ``jac``/``xdot`` hold levels 1-3 (3's two rows last, used while
        the tilt task is active), ``limits`` level 4."""
        n_abs = top - 6
        if not self.tilt_active:
            jac, xdot = jac[:top], xdot[:top]
        tilt_rows = 2 if self.tilt_active else 0
        if limits is None:
            return self.solver.solve_stacked(jac, xdot, (6, n_abs, tilt_rows, 0))
        return self.solver.solve_stacked(np.concatenate((jac, limits[0])),
                                         np.concatenate((xdot, limits[1])),
                                         (6, n_abs, tilt_rows, limits[0].shape[0]))


def relative_drift(p_r0: np.ndarray, r_r0: np.ndarray, state: CooperativeState
                   ) -> tuple[float, float]:
    """Drift from the relative pose ``(p_r0 (3,) m, r_r0 (3, 3))``: translation m, rotation rad."""
    return (float(np.linalg.norm(state.p_r - p_r0)),
            float(np.linalg.norm(pin.log3(r_r0.T @ state.r_r))))
