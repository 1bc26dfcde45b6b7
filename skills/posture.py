"""Final and bounce postures as nonlinear programs (seed 000 §2.2, eq. 6-15), solved by SQP.

Problem Pa (seed 000, eq. 6-10), the final posture of a reach::

    min_θf  Σ_k (θf,k − θ0,k)²                                      (6)
    s.t.    tip position(θf) = target position                       (7)
            tip orientation(θf) = target orientation                 (8)
            lower ≤ θf ≤ upper                                       (10)

This module solves Pa without the obstacle constraints (9) and Pb against the
table only; :mod:`skills.avoidance` adds eq. 9 and the obstacle part of eq. 13
(arm spheres against objects and the other arm) when the scene has obstacles.

Orientation (8) is three equalities on the tip
axes ``x``, ``y``, ``z`` against the target axes ``xd``, ``yd``, ``zd``:
``z·xd = 0``, ``z·yd = 0``, ``x·yd = 0``, plus the branch inequalities
``z·zd ≥ 0`` and (unless the gripper is symmetric) ``x·xd ≥ 0``. A parallel
gripper is symmetric under a half turn about its approach axis, so by default
either branch is accepted and the solver keeps the one nearer θ0.

Problem Pb (seed 000, eq. 11-15), the bounce posture::

    min_θb  Σ_k (θb,k − θ0,k)²                                      (11)
    s.t.    lower ≤ θ(t_i) ≤ upper at every sample t_i               (12)
            clearance points of θ(t_i) above the table               (13, 14)
            lower ≤ θb ≤ upper                                       (15)

with θ(t) from seed 000 eq. 3-5 (see :mod:`skills.motion`). The table is the
only obstacle: each clearance point (tip, fingers) must stay above a given
height at every interior sample.

The kinematics are casadi expressions built here from the pinocchio model
(joint placements, joint types, frame placements), because the pip wheel of
pinocchio has no ``pinocchio.casadi`` (LIBRARY-NOTES). Each program is solved
by casadi's ``sqpmethod`` and, when that fails, by IPOPT (:class:`NlpPair`):
the same cost and constraints, a cheaper method for 7 variables (Pa's QPs by
qrqp; Pb's by DAQP, then qpOASES when DAQP's SQP fails: see the options). Before IPOPT,
Pa's SQP is tried from other initial points of the same program (the first
joint turned to the target, :func:`skills.kinematics.aimed_start`, then the
last joint turned to the target's yaw, :func:`skills.kinematics.aimed_wrist`):
only the starting point changes, never the cost (eq. 6) or the constraints. Pb's joint
limits at the samples (eq. 12) are passed as the equivalent bounds on θb
(:func:`sample_bounds`). Each solver is built once per arm and process
(:func:`solver_for`); the solvers' output is silenced.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Hashable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import pinocchio as pin

from forethought.skills.kinematics import (
    ArmKinematics,
    aimed_start,
    aimed_wrist,
    reach_bounds_for,
    reach_gap,
    reach_message,
    rotation_error,
)
from forethought.skills.motion import bounce_shape, minimum_jerk_shape

_IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "print_time": 0,
    "ipopt.sb": "yes",
    "ipopt.max_iter": 200,
    "ipopt.tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-7,
    "ipopt.acceptable_tol": 1e-6,
    "ipopt.mu_strategy": "adaptive",
}

_SQP_QUIET: dict[str, Any] = {
    "print_time": 0, "print_header": False, "print_iteration": False, "print_status": False,
    "error_on_fail": False, "max_iter": 100,
}
#: Iterations of one QP of Pa's SQP: qrqp can cycle on a degenerate QP (0.3-0.7 s seen, its
#: default cap is 1000); a capped QP counts as a failed SQP start.
QRQP_MAX_ITER = 50
#: Pa: casadi's SQP with the exact Hessian of the Lagrangian, reflected to positive definite
#: where the constraint curvature makes it indefinite, and the active-set QP solver qrqp.
#: IPOPT spends about 1 ms per iteration on its own bookkeeping for these 7-variable
#: programs (10-17 ms a solve, measured); this SQP solves the same program in 1-2 ms.
SQP_PA_OPTIONS: dict[str, Any] = dict(
    _SQP_QUIET, qpsol="qrqp", convexify_strategy="eigen-reflect",
    qpsol_options={"print_iter": False, "print_header": False, "print_info": False,
                   "error_on_fail": False, "max_iter": QRQP_MAX_ITER})
#: Pa with the obstacle rows of eq. 9 (about 70 inequalities): the same SQP with the dense QP
#: solver DAQP, whose QPs there take a fraction of qrqp's 1-2 ms; it stops at 12 iterations
#: (failing on an infeasible linearisation, or slow), and then the qrqp SQP
#: (SQP_PA_OPTIONS) runs from the same start before IPOPT. qpOASES was used before: casadi
#: keeps one qpOASES instance per QP solver and hot-starts every QP from the working set of
#: the one before, also across solves, so an answer depended on what had been solved before
#: it (determinism, DESIGN.md). DAQP and qrqp keep no state between calls.
SQP_PA_OBSTACLE_OPTIONS: dict[str, Any] = dict(
    SQP_PA_OPTIONS, qpsol="daqp", max_iter=12, show_eval_warnings=False,
    qpsol_options={"error_on_fail": False})
#: Pb: the same SQP with the cost's Hessian 2I as the Hessian (Gauss-Newton: the curvature
#: of the many sample constraints is left out; it costs more to evaluate than the
#: iterations it saves) and a dense QP solver for the hundreds of inequality rows on 7
#: variables (qrqp takes seconds there, measured): DAQP, a dual active-set solver that keeps
#: no state between calls, so the Pb answers it finds are independent of history
#: (determinism, DESIGN.md); on the bench-plan problems its medians were below qpOASES'.
#: Its dual tolerance is 1e-4 (casadi's default 1e-6): the Gauss-Newton steps converge
#: linearly, and the last digits cost a third of the iterations while moving the cost by
#: less than 1e-7 rad² (measured on the bench-plan problems). It stops at 20 iterations
#: (its successes there took 3-12, a few 19-58).
SQP_PB_OPTIONS: dict[str, Any] = dict(
    _SQP_QUIET, qpsol="daqp", tol_du=1e-4, show_eval_warnings=False, max_iter=20,
    qpsol_options={"error_on_fail": False})
#: Pb's second SQP (NlpPair), when the first fails: the same with qpOASES (6-11 iterations
#: where DAQP stopped), which solves the QPs DAQP gives up on (an infeasible linearisation:
#: DAQP's step comes back infinite). casadi keeps one qpOASES instance per QP solver and
#: hot-starts every QP from the working set of the one before, also across solves: these
#: answers depend in their last digits (1e-16 to 3e-15 rad seen) on what was solved before.
SQP_PB_SECOND_OPTIONS: dict[str, Any] = dict(
    SQP_PB_OPTIONS, qpsol="qpoases", max_iter=100,
    qpsol_options={"printLevel": "none", "error_on_fail": False, "sparse": False})


#: IPOPT as Pb's fallback: with a quasi-Newton Hessian, because building the exact Hessian of
#: the hundreds of sample constraints takes seconds per program (10 s with 3 obstacles).
IPOPT_PB_OPTIONS: dict[str, Any] = dict(_IPOPT_OPTIONS,
                                        **{"ipopt.hessian_approximation": "limited-memory"})


def gauss_newton_hessian(x: ca.SX, par: ca.SX, n_g: int) -> ca.Function:
    """The Hessian of the Lagrangian of ``min |x - θ0|²`` without the constraints' curvature.

    ``σ·2I`` (upper triangle), with the inputs casadi's ``hess_lag`` option expects.
    """
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", n_g)
    h = ca.triu(2.0 * lam_f * ca.SX.eye(x.shape[0]))
    return ca.Function("nlp_hess_l", [x, par, lam_f, lam_g], [h],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])


class NlpPair:
    """One program solved by casadi's SQP first and by IPOPT when the SQP fails.

    Both are built once (``nlp`` as for ``casadi.nlpsol``); :meth:`solve` returns
    the solution and the name of the solver that produced it. ``accept`` decides
    whether the SQP's answer stands (it must also report success).
    """

    def __init__(self, name: str, nlp: dict[str, ca.SX], sqp_options: dict[str, Any],
                 ipopt_options: dict[str, Any] | None = None,
                 second_sqp_options: dict[str, Any] | None = None) -> None:
        with _quiet_stdout():  # qpOASES prints its licence banner when a QP is created
            self.sqp = ca.nlpsol(name + "_sqp", "sqpmethod", nlp, sqp_options)
            # Optionally a second SQP (other options, e.g. another QP solver) from x0 before IPOPT.
            self.sqp2 = (None if second_sqp_options is None
                         else ca.nlpsol(name + "_sqp2", "sqpmethod", nlp, second_sqp_options))
        self.ipopt = ca.nlpsol(name + "_ipopt", "ipopt", nlp, ipopt_options or _IPOPT_OPTIONS)
        self.status = ""
        self.iterations = 0
        self.cpu_times: list[float] = []  # s, process time of each solve (for benchmarks)

    def solve(self, accept: Any, starts: Sequence[np.ndarray] = (),
              **args: Any) -> tuple[dict[str, Any], str, bool]:
        """(solution, "sqp" or "ipopt", whether the solver reported success).

        The SQP runs from ``args['x0']`` (then the second SQP, if built, from there
        too) and then from each of ``starts`` (other initial points of the same
        program) until one answer is accepted; IPOPT runs from ``x0`` only when
        none is.
        """
        c0 = time.process_time()
        try:
            return self._solve(accept, starts, **args)
        finally:
            self.cpu_times.append(time.process_time() - c0)

    def _solve(self, accept: Any, starts: Sequence[np.ndarray],
               **args: Any) -> tuple[dict[str, Any], str, bool]:
        self.iterations = 0
        statuses: list[str] = []
        # The first SQP from x0, the second SQP from x0, then the first from the other starts.
        runs = [(self.sqp, args["x0"])] + ([] if self.sqp2 is None else [(self.sqp2, args["x0"])])
        runs += [(self.sqp, x) for x in starts]
        for solver, x0 in runs:
            sol = solver(**dict(args, x0=x0))
            st = solver.stats()
            statuses.append(str(st.get("return_status", "?")))
            self.status = ", ".join(statuses)
            self.iterations += int(st.get("iter_count", 0))
            if bool(st.get("success", False)) and accept(sol):
                return sol, "sqp", True
        sol = self.ipopt(**args)
        st = self.ipopt.stats()
        self.status = f"SQP: {self.status}; IPOPT: {st.get('return_status', '?')}"
        self.iterations += int(st.get("iter_count", 0))
        return sol, "ipopt", bool(st.get("success", False))


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Send the process's file descriptor 1 to /dev/null meanwhile (C libraries print there)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def sample_bounds(theta0: np.ndarray, thetaf: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray, s: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on θb (n,) rad equivalent to eq. 12 at the samples together with eq. 15.

    At sample ``i`` joint ``k`` is ``θ0 + (θf − θ0) s_i + (θb − θ0) b_i`` (seed 000 eq.
    3-5), affine in θb,k alone with slope ``b_i > 0``, so ``lower ≤ θ(t_i) ≤ upper``
    is an interval of θb,k; their intersection with ``lower ≤ θb ≤ upper`` (eq. 15)
    is the same feasible set as the 2·n·len(s) rows, as two bounds per joint. It
    always contains θ0 (the direct movement stays within the limits).

    Parameters
    ----------
    theta0, thetaf, lower, upper : (n,) arrays, rad
    s, b : (m,) arrays
        The minimum-jerk and bounce shapes at the interior samples (``b > 0``).
    """
    lo, hi = np.array(lower, dtype=float), np.array(upper, dtype=float)
    for si, bi in zip(s, b, strict=True):
        at_zero = theta0 + (thetaf - theta0) * si - theta0 * bi
        lo = np.maximum(lo, (lower - at_zero) / bi)
        hi = np.minimum(hi, (upper - at_zero) / bi)
    return lo, np.maximum(hi, lo)


#: ``PostureResult.method`` of a solution of the nonlinear program (by either solver;
#: ``PostureResult.solver`` says which).
NLP = "nlp"

#: Slack (m) beyond the tolerances by which a tip pose must miss the sampled reach range
#: (:class:`skills.kinematics.ReachBounds`) before Pa refuses it unsolved: the sampled range
#: can be a little narrower than the true one.
REACH_SLACK = 0.002

#: Interior samples of the trajectory at which Pb checks the table (seed 000, t_i of eq. 13-14).
BOUNCE_SAMPLES = 20


# --------------------------------------------------------------------------- symbolic kinematics


def _rot_axis(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rotation matrix about a unit ``axis`` (3,) by a symbolic ``angle`` (Rodrigues)."""
    x, y, z = (float(v) for v in axis / np.linalg.norm(axis))
    c, s = ca.cos(angle), ca.sin(angle)
    k = ca.SX(np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]))
    return ca.SX.eye(3) + s * k + (1 - c) * (k @ k)


def _joint_motion(jmodel: object, qj: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(rotation, translation) of a one-dof joint at symbolic ``qj``."""
    name = jmodel.shortname()  # type: ignore[attr-defined]
    axes = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]),
            "Z": np.array([0.0, 0.0, 1.0])}
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return _rot_axis(axes[name[-1]], qj), ca.SX.zeros(3)
    if name in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return ca.SX.eye(3), ca.SX(axes[name[-1]]) * qj
    if name == "JointModelRevoluteUnaligned":
        return _rot_axis(np.asarray(jmodel.extract().axis), qj), ca.SX.zeros(3)  # type: ignore[attr-defined]
    if name == "JointModelPrismaticUnaligned":
        return ca.SX.eye(3), ca.SX(np.asarray(jmodel.extract().axis)) * qj  # type: ignore[attr-defined]
    raise ValueError(f"posture: joint type {name} is not supported (expected a revolute or "
                     f"prismatic one-dof joint)")


def symbolic_joints(kin: ArmKinematics, q: ca.SX) -> tuple[list[ca.SX], list[ca.SX]]:
    """World rotations (3, 3) and positions (3,) of every joint of the reduced model at ``q``.

    Indexed as pinocchio's joints (0 is the universe); ``q`` (n,) is in
    ``ArmSpec.joints`` order (rad).
    """
    model = kin.model
    qp = [q[int(np.flatnonzero(kin.perm == k)[0])] for k in range(kin.n)]
    rot: list[ca.SX] = [ca.SX.eye(3)]
    pos: list[ca.SX] = [ca.SX.zeros(3)]
    for j in range(1, model.njoints):
        parent = model.parents[j]
        place: pin.SE3 = model.jointPlacements[j]
        r_par = rot[parent] @ ca.SX(place.rotation)
        p_par = pos[parent] + rot[parent] @ ca.SX(place.translation)
        jr, jp = _joint_motion(model.joints[j], qp[model.joints[j].idx_q])
        rot.append(r_par @ jr)
        pos.append(p_par + r_par @ jp)
    return rot, pos


def symbolic_frames(
    kin: ArmKinematics, q: ca.SX, frames: Sequence[str]
) -> list[tuple[ca.SX, ca.SX]]:
    """World (position (3,), rotation (3, 3)) casadi expressions of ``frames`` at angles ``q``.

    Parameters
    ----------
    kin : ArmKinematics
        Its reduced pinocchio model (base pose applied) defines the chain.
    q : casadi.SX (n,)
        Joint angles in ``ArmSpec.joints`` order (rad).
    frames : sequence of str
        Frame names of the model.
    """
    model = kin.model
    rot, pos = symbolic_joints(kin, q)
    out = []
    for f in frames:
        frame = model.frames[kin.frame_id(f)]
        j = frame.parentJoint
        out.append((pos[j] + rot[j] @ ca.SX(frame.placement.translation),
                    rot[j] @ ca.SX(frame.placement.rotation)))
    return out


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class PostureResult:
    """A solved posture: ``q`` (n,) rad, errors of the tip (m, rad), how it was found.

    ``method`` is ``"nlp"`` (:data:`NLP`) when the nonlinear program was solved and
    ``"dls"`` when the damped-least-squares fallback was used; ``solver`` says which
    solver answered: ``"sqp"``, ``"ipopt"`` (the SQP failed) or ``"dls"``, or ``""`` when
    none ran (:func:`skills.avoidance.collision_free_posture` ruled the tip pose out by the
    spheres rigid with the tip). ``success`` says
    whether the constraints hold within the tolerances; ``message`` says why not.
    """

    q: np.ndarray
    success: bool
    method: str
    position_error: float = 0.0
    rotation_error: float = 0.0
    solve_time: float = 0.0  # s, wall clock
    message: str = ""
    extra: dict[str, float] = field(default_factory=dict)
    solver: str = ""


def grasp_rotation(yaw: float) -> np.ndarray:
    """Top-down grasp orientation ``Rz(yaw) · Rx(π)`` (3, 3): tip z axis along world −z."""
    c, s = np.cos(yaw), np.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return rz @ np.diag([1.0, -1.0, -1.0])


# --------------------------------------------------------------------------- the solver


class PostureSolver:
    """Solvers of Pa and Pb for one arm (build with :func:`solver_for`, which caches).

    Each program is built once as an SQP (:data:`SQP_PA_OPTIONS`,
    :data:`SQP_PB_OPTIONS`) with IPOPT as its fallback (:class:`NlpPair`);
    ``build_time`` (s) is what building them took.
    """

    def __init__(self, kin: ArmKinematics) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        self.kin = kin
        n = kin.n
        x = ca.SX.sym("theta", n)
        (p_tip, r_tip), = symbolic_frames(kin, x, [kin.arm.tip_frame])
        self.fk_function = ca.Function("tip_fk", [x], [p_tip, r_tip])
        # ---- Pa: parameters theta0 (n), target position (3), target rotation (9, column-major)
        par = ca.SX.sym("par", n + 12)
        th0, pt = par[:n], par[n:n + 3]
        rd = ca.reshape(par[n + 3:], 3, 3)
        g = ca.vertcat(*pose_constraints(p_tip, r_tip, pt, rd))
        cost = ca.sumsqr(x - th0)
        self._pa = NlpPair("posture_pa", {"x": x, "p": par, "f": cost, "g": g}, SQP_PA_OPTIONS)
        # ---- Pb: parameters theta0 (n), thetaf (n); the table rows of every interior sample.
        # Eq. 12 (joint limits at the samples) is folded into the bounds (sample_bounds).
        parb = ca.SX.sym("parb", 2 * n)
        b0, bf = parb[:n], parb[n:]
        taus = np.arange(1, BOUNCE_SAMPLES + 1) / (BOUNCE_SAMPLES + 1)
        s, _, _ = minimum_jerk_shape(taus)
        b, _, _ = bounce_shape(taus)
        gb_z = []
        for si, bi in zip(s, b, strict=True):
            qi = b0 + (bf - b0) * float(si) + (x - b0) * float(bi)
            gb_z += [p[2] for p, _ in symbolic_frames(kin, qi, kin.clearance_frames)]
        self._pb = NlpPair("posture_pb", {"x": x, "p": parb, "f": ca.sumsqr(x - b0),
                                          "g": ca.vertcat(*gb_z)},
                           dict(SQP_PB_OPTIONS,
                                hess_lag=gauss_newton_hessian(x, parb, len(gb_z))),
                           IPOPT_PB_OPTIONS,
                           second_sqp_options=dict(
                               SQP_PB_SECOND_OPTIONS,
                               hess_lag=gauss_newton_hessian(x, parb, len(gb_z))))
        self.bounce_taus = taus
        self.bounce_s, self.bounce_b = s, b
        self._n_points = len(kin.clearance_frames)
        self.build_time = time.perf_counter() - t0
        self.build_cpu = time.process_time() - c0

    # ------------------------------------------------------------------ Pa

    def final_posture(
        self,
        theta0: np.ndarray,
        position: np.ndarray,
        rotation: np.ndarray,
        *,
        symmetric: bool = True,
        guess: np.ndarray | None = None,
        position_tol: float = 1e-3,
        rotation_tol: float = 1e-2,
        reach_test: bool = True,
    ) -> PostureResult:
        """Solve Pa from ``theta0`` for a tip pose; fall back to DLS IK if the solvers fail.

        A tip pose outside the arm's reach (:func:`skills.kinematics.reach_gap` beyond
        what the tolerances and :data:`REACH_SLACK` allow) fails at once, with a message
        that says so, before any solver runs (``reach_test`` False skips the test).

        Parameters
        ----------
        theta0 : (n,) array_like
            Initial posture (rad); the cost is the squared distance to it (eq. 6).
        position : (3,) array_like
            Target tip position, world frame (m).
        rotation : (3, 3) array_like
            Target tip rotation, world frame.
        symmetric : bool
            Accept the tip rotated by π about its z axis (a parallel gripper).
        guess : (n,) array_like, optional
            Initial point of the solver (a warm start); ``theta0`` by default.
        position_tol, rotation_tol : float
            Errors (m, rad) up to which the result counts as success.

        Returns
        -------
        PostureResult
            ``solver`` is ``"sqp"``, ``"ipopt"`` (the SQP failed), ``"dls"``, or ``""``
            when the reach test ruled the pose out (``extra['reach_gap']``, m).
        """
        t0 = time.perf_counter()
        kin = self.kin
        th0 = np.clip(np.asarray(theta0, dtype=float), kin.lower, kin.upper)
        pt = np.asarray(position, dtype=float)
        rd = np.asarray(rotation, dtype=float)
        bounds = reach_bounds_for(kin) if reach_test else None
        if bounds is not None:
            # The tolerances let the wrist point sit a little off the target's (the position
            # error, plus the rotation error at the wrist point's lever arm).
            gap = reach_gap(bounds, pt, rd)
            if gap > position_tol + rotation_tol * float(np.linalg.norm(bounds.wrist)) \
                    + REACH_SLACK:
                return PostureResult(th0, False, NLP, solve_time=time.perf_counter() - t0,
                                     message=reach_message(bounds, pt, rd),
                                     extra={"reach_gap": gap})
        par = np.concatenate([th0, pt, rd.reshape(-1, order="F")])
        lbg = np.array([0.0] * 6 + [0.0, -1.5 if symmetric else 0.0])
        ubg = np.array([0.0] * 6 + [1.5, 1.5])
        x0 = th0 if guess is None else np.clip(np.asarray(guess, dtype=float),
                                               kin.lower, kin.upper)

        def holds(sol: dict[str, Any]) -> bool:
            q = self._clip(np.asarray(sol["x"]).reshape(-1))
            ep, er = self._pose_errors(q, pt, rd, symmetric)
            return ep <= position_tol and er <= rotation_tol

        # A second SQP start with the first joint turned to the target before IPOPT: from a
        # start facing away the SQP's steps can stall (the linearised program has no step).
        # A third with the last joint also turned so the tip's x axis meets the target's: with
        # one half turn only (symmetric False) the branch row can leave the SQP no step.
        aimed = aimed_start(kin, x0, pt)
        starts = [] if aimed is None else [aimed]
        wrist = aimed_wrist(kin, x0 if aimed is None else aimed, rd, symmetric=symmetric)
        starts += [] if wrist is None else [wrist]
        sol, method, _ = self._pa.solve(holds, starts, x0=x0, p=par, lbx=kin.lower,
                                        ubx=kin.upper, lbg=lbg, ubg=ubg)
        elapsed = time.perf_counter() - t0
        status = self._pa.status
        q = self._clip(np.asarray(sol["x"]).reshape(-1))
        ep, er = self._pose_errors(q, pt, rd, symmetric)
        if ep <= position_tol and er <= rotation_tol and self._within_limits(q):
            return PostureResult(q, True, NLP, ep, er, elapsed,
                                 extra={"iterations": float(self._pa.iterations)}, solver=method)
        # Fallback: DLS from theta0 toward the nearer of the two symmetric rotations.
        t1 = time.perf_counter()
        targets = [rd, rd @ np.diag([-1.0, -1.0, 1.0])] if symmetric else [rd]
        best = None
        for r in targets:
            ik = kin.ik_dls(th0, pt, r, max_iterations=200, damping=0.05)
            if best is None or (ik.position_error, ik.rotation_error) < (best.position_error,
                                                                        best.rotation_error):
                best = ik
        assert best is not None
        elapsed += time.perf_counter() - t1
        ok = best.position_error <= position_tol and best.rotation_error <= rotation_tol
        dls = ("did" if ok else f"did not either (tip error "
               f"{best.position_error * 1000:.1f} mm, {best.rotation_error:.3f} rad)")
        msg = (f"the solvers did not solve the final posture ({status}; tip error "
               f"{ep * 1000:.1f} mm, {er:.3f} rad); damped least squares {dls}")
        return PostureResult(best.q, ok, "dls", best.position_error, best.rotation_error,
                             elapsed, msg, solver="dls")

    def _pose_errors(self, q: np.ndarray, pt: np.ndarray, rd: np.ndarray,
                     symmetric: bool) -> tuple[float, float]:
        p, r = self.kin.fk(q)
        er = float(np.linalg.norm(rotation_error(rd, r)))
        if symmetric:
            er = min(er, float(np.linalg.norm(rotation_error(rd @ np.diag([-1.0, -1.0, 1.0]), r))))
        return float(np.linalg.norm(p - pt)), er

    def _clip(self, q: np.ndarray) -> np.ndarray:
        """The solver's ``x`` (n,) rad clipped to the joint limits.

        IPOPT relaxes every bound by its ``bound_relax_factor`` (1e-8 by default),
        so a posture at a joint limit comes back up to about 3e-8 rad beyond it,
        which the robot's arbitrator (slack 1e-9) rejects (seen on the iiwa's
        joint 7 at 3.0543 rad in grasp_fallback).
        """
        return np.clip(q, self.kin.lower, self.kin.upper)

    def _within_limits(self, q: np.ndarray) -> bool:
        return bool(np.all(q >= self.kin.lower - 1e-7) and np.all(q <= self.kin.upper + 1e-7))

    # ------------------------------------------------------------------ Pb

    def bounce_posture(
        self,
        theta0: np.ndarray,
        thetaf: np.ndarray,
        min_heights: np.ndarray,
        guess: np.ndarray,
    ) -> PostureResult:
        """Solve Pb: the bounce posture nearest ``theta0`` whose movement clears the table.

        Parameters
        ----------
        theta0, thetaf : (n,) array_like
            Initial and final postures (rad).
        min_heights : (k,) array_like
            Lowest allowed world z (m) of each of ``kin.clearance_frames``.
        guess : (n,) array_like
            Initial point (rad), for example a raised via-posture.

        Returns
        -------
        PostureResult
            ``q`` is θb; ``extra['clearance']`` the lowest margin (m) over the samples.
        """
        kin = self.kin
        th0, thf = np.asarray(theta0, dtype=float), np.asarray(thetaf, dtype=float)
        heights = np.asarray(min_heights, dtype=float)
        if heights.shape != (self._n_points,):
            raise ValueError(f"min_heights: expected shape ({self._n_points},), "
                             f"got {heights.shape}")
        m = BOUNCE_SAMPLES
        lbg = np.tile(heights, m)
        lbx, ubx = sample_bounds(th0, thf, kin.lower, kin.upper, self.bounce_s, self.bounce_b)

        def holds(sol: dict[str, Any]) -> bool:
            return bool(np.min(np.asarray(sol["g"]).reshape(-1) - lbg) >= -1e-6)

        t0 = time.perf_counter()
        sol, method, solved = self._pb.solve(
            holds, x0=np.clip(guess, lbx, ubx), p=np.concatenate([th0, thf]), lbx=lbx, ubx=ubx,
            lbg=lbg, ubg=np.full(lbg.shape, np.inf))
        elapsed = time.perf_counter() - t0
        q = np.clip(np.asarray(sol["x"]).reshape(-1), lbx, ubx)
        gz = np.asarray(sol["g"]).reshape(-1)
        margin = float(np.min(gz - lbg))
        ok = solved and margin >= -1e-4
        msg = "" if ok else (f"no solver found a bounce posture ({self._pb.status}; "
                             f"lowest clearance {margin * 1000:.1f} mm)")
        return PostureResult(q, ok, NLP, solve_time=elapsed, message=msg,
                             extra={"clearance": margin}, solver=method)


def pose_constraints(p_tip: ca.SX, r_tip: ca.SX, pt: ca.SX, rd: ca.SX) -> list[ca.SX]:
    """Rows of eq. 7-8 (module docstring): 3 position, 3 orientation equalities, 2 branches."""
    xd, yd, zd = rd[:, 0], rd[:, 1], rd[:, 2]
    xa, za = r_tip[:, 0], r_tip[:, 2]
    return [p_tip - pt, ca.dot(za, xd), ca.dot(za, yd), ca.dot(xa, yd), ca.dot(za, zd),
            ca.dot(xa, xd)]


_SOLVERS: dict[Hashable, PostureSolver] = {}


def solver_for(kin: ArmKinematics) -> PostureSolver:
    """The :class:`PostureSolver` of an arm, built on first use and cached for the process."""
    solver = _SOLVERS.get(kin.key)
    if solver is None:
        solver = PostureSolver(kin)
        _SOLVERS[kin.key] = solver
    return solver
