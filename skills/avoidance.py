"""Pa and Pb with obstacles: the arm's spheres keep clear of objects, the table and the other arm.

Seed 000 (000_6e7853b1a6163d39.txt, §2.3) adds to the final-posture problem
Pa the obstacle constraints (9), "nonlinear functions of the obstacles pose
and arm-hand", at the final posture, and to the bounce problem Pb the same
constraints along the movement (13) at the samples t_i; each arm and hand is
a set of spheres and each obstacle an ellipsoid. Here, with the spheres of
:class:`~skills.collision.ArmSpheres` (centre ``c_i(θ)``, radius ``r_i``) and
the clearance ``m`` of the embodiment's ``[collision]`` section:

* object (box or cylinder, centre ``o``, rotation ``R``, half sizes ``h``):
  with ``l = Rᵀ (c_i − o) / (h + r_i + m)`` (element-wise), the bounding
  superellipsoid of exponent 4::

      box:       (l_x⁴ + l_y⁴ + l_z⁴)^¼ ≥ 1
      cylinder:  ((l_x² + l_y²)² + l_z⁴)^¼ ≥ 1                        (9, 13)

* sphere obstacle (a spherical object, or a sphere of the other arm at its
  current posture, centre ``o``, radius ``ρ``): ``|c_i − o|² ≥ (r_i + ρ + m)²``;
* table (top at ``z_t``): ``c_i,z − r_i ≥ z_t + m`` for the arm's spheres
  other than the gripper's (the tip and fingers keep their own table bounds,
  as in :mod:`skills.posture`).

The spheres rigid with the tip (hand, fingers, last link, a held object) are
where the tip pose puts them at every posture, so a tip pose where they come
within the margin rules Pa with eq. 9 out before any solve
(:func:`skills.collision.tip_pose_hit`, :func:`collision_free_posture`).

The programs are built once per arm and obstacle count (the obstacles are
casadi parameters) and cached (:func:`avoiding_solver_for`); a call passes
the current poses and warm-starts from the caller's guess. The smooth bounds
only steer the solver: whether a posture or path is clear is decided by the
exact distances of :func:`skills.collision.closest_hit`.
"""

from __future__ import annotations

import time
from collections.abc import Hashable, Sequence
from dataclasses import replace
from typing import Any

import casadi as ca
import numpy as np

from forethought.skills.collision import (
    ArmSpheres,
    Hit,
    Obstacle,
    closest_hit,
    signed_distance,
    tip_pose_hit,
)
from forethought.skills.kinematics import ArmKinematics, aimed_start
from forethought.skills.motion import JointTrajectory, bounce_shape, minimum_jerk_shape
from forethought.skills.posture import (
    BOUNCE_SAMPLES,
    IPOPT_PB_OPTIONS,
    NLP,
    SQP_PA_OBSTACLE_OPTIONS,
    SQP_PA_OPTIONS,
    SQP_PB_OPTIONS,
    SQP_PB_SECOND_OPTIONS,
    NlpPair,
    PostureResult,
    gauss_newton_hessian,
    pose_constraints,
    sample_bounds,
    solver_for,
    symbolic_joints,
)

#: At most this many boxes/cylinders, and sphere obstacles, enter a program (the nearest).
MAX_SHAPES = 4
MAX_POINTS = 6
#: Pb checks the obstacles at every OBSTACLE_STRIDE-th of its BOUNCE_SAMPLES samples.
OBSTACLE_STRIDE = 2
_SHAPE_PARAMS = 16  # centre 3, rotation 9 (column-major), half sizes 3, box flag 1
_POINT_PARAMS = 4  # centre 3, radius 1


def split_obstacles(obstacles: Sequence[Obstacle], near: np.ndarray
                    ) -> tuple[list[Obstacle], list[Obstacle]]:
    """Boxes/cylinders and sphere obstacles nearest to the points ``near`` (k, 3) m, capped."""
    pts = np.asarray(near, dtype=float).reshape(-1, 3)

    def dist(ob: Obstacle) -> float:
        return float(np.min(np.linalg.norm(pts - ob.center, axis=1)) - np.max(ob.half))

    shapes = sorted((o for o in obstacles if o.kind != "sphere"), key=dist)[:MAX_SHAPES]
    points = sorted((o for o in obstacles if o.kind == "sphere"), key=dist)[:MAX_POINTS]
    return shapes, points


def _pack(shapes: Sequence[Obstacle], points: Sequence[Obstacle]) -> np.ndarray:
    rows = [np.concatenate([o.center, o.rotation.reshape(-1, order="F"), o.half,
                            [1.0 if o.kind == "box" else 0.0]]) for o in shapes]
    rows += [np.concatenate([o.center, [o.half[0]]]) for o in points]
    return np.concatenate(rows) if rows else np.zeros(0)


def _obstacle_g(centers: list[ca.SX], radii: np.ndarray, par: ca.SX, margin: ca.SX,
                n_shapes: int, n_points: int) -> list[ca.SX]:
    """Constraint expressions (lower bound 1 for shapes, 0 for points), see module docstring."""
    g: list[ca.SX] = []
    for k in range(n_shapes):
        o = par[k * _SHAPE_PARAMS: (k + 1) * _SHAPE_PARAMS]
        c0, rot, half, is_box = o[0:3], ca.reshape(o[3:12], 3, 3), o[12:15], o[15]
        for c, r in zip(centers, radii, strict=True):
            lv = (rot.T @ (c - c0)) / (half + float(r) + margin)
            box = lv[0] ** 4 + lv[1] ** 4
            cyl = (lv[0] ** 2 + lv[1] ** 2) ** 2
            # The fourth root: a distance-like value (1 on the bound), well scaled far away.
            g.append(ca.sqrt(ca.sqrt(is_box * box + (1 - is_box) * cyl + lv[2] ** 4)))
    base = n_shapes * _SHAPE_PARAMS
    for k in range(n_points):
        o = par[base + k * _POINT_PARAMS: base + (k + 1) * _POINT_PARAMS]
        for c, r in zip(centers, radii, strict=True):
            g.append(ca.sumsqr(c - o[0:3]) - (float(r) + o[3] + margin) ** 2)
    return g


class AvoidingSolver:
    """Pa (eq. 6-10 with 9) and Pb (eq. 11-15 with 13) for one arm and obstacle count.

    Each is an :class:`~skills.posture.NlpPair` (casadi's SQP, IPOPT when it fails),
    built once; ``build_time`` (s) is what building both took.
    """

    def __init__(self, kin: ArmKinematics, spheres: ArmSpheres, n_shapes: int,
                 n_points: int) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        self.kin, self.spheres = kin, spheres
        self.n_shapes, self.n_points = n_shapes, n_points
        n = kin.n
        self.arm_idx = np.flatnonzero(~spheres.gripper)
        self.pa_idx = self.arm_idx
        n_obs = n_shapes * _SHAPE_PARAMS + n_points * _POINT_PARAMS
        x = ca.SX.sym("theta", n)
        # ---- Pa: theta0 (n), target (3), rotation (9), margin (1), obstacles
        par = ca.SX.sym("par", n + 13 + n_obs)
        th0, pt, rd = par[:n], par[n:n + 3], ca.reshape(par[n + 3:n + 12], 3, 3)
        margin, obs = par[n + 12], par[n + 13:]
        rot, pos = symbolic_joints(kin, x)
        (p_tip, r_tip), = _frames(kin, rot, pos, [kin.arm.tip_frame])
        cs = _centers(spheres, rot, pos)
        g = pose_constraints(p_tip, r_tip, pt, rd)
        g += [cs[i][2] - float(spheres.radii[i]) - margin for i in self.pa_idx]
        # Eq. 9 for the arm's spheres; the gripper's are fixed by the tip pose (eq. 7-8).
        g += _obstacle_g([cs[i] for i in self.pa_idx], spheres.radii[self.pa_idx], obs,
                         margin, n_shapes, n_points)
        self._pa = NlpPair("avoid_pa", {"x": x, "p": par, "f": ca.sumsqr(x - th0),
                                        "g": ca.vertcat(*g)}, SQP_PA_OBSTACLE_OPTIONS,
                           second_sqp_options=SQP_PA_OPTIONS)
        # ---- Pb: theta0, thetaf, margin, obstacles; eq. 12 is folded into the bounds.
        parb = ca.SX.sym("parb", 2 * n + 1 + n_obs)
        b0, bf, mb, obsb = parb[:n], parb[n:2 * n], parb[2 * n], parb[2 * n + 1:]
        taus = np.arange(1, BOUNCE_SAMPLES + 1) / (BOUNCE_SAMPLES + 1)
        s, _, _ = minimum_jerk_shape(taus)
        b, _, _ = bounce_shape(taus)
        self.bounce_s, self.bounce_b = s, b
        gz, gt, go = [], [], []
        for i, (si, bi) in enumerate(zip(s, b, strict=True)):
            qi = b0 + (bf - b0) * float(si) + (x - b0) * float(bi)
            rot_i, pos_i = symbolic_joints(kin, qi)  # once per sample, for frames and spheres
            gz += [p[2] for p, _ in _frames(kin, rot_i, pos_i, kin.clearance_frames)]
            if i % OBSTACLE_STRIDE == OBSTACLE_STRIDE - 1:
                ci = _centers(spheres, rot_i, pos_i)
                gt += [ci[k][2] - float(spheres.radii[k]) - mb for k in self.arm_idx]
                go += _obstacle_g(ci, spheres.radii, obsb, mb, n_shapes, n_points)
        gb = ca.vertcat(*gz, *gt, *go)
        self._pb = NlpPair("avoid_pb", {"x": x, "p": parb, "f": ca.sumsqr(x - b0), "g": gb},
                           dict(SQP_PB_OPTIONS,
                                hess_lag=gauss_newton_hessian(x, parb, gb.shape[0])),
                           IPOPT_PB_OPTIONS,
                           second_sqp_options=dict(
                               SQP_PB_SECOND_OPTIONS,
                               hess_lag=gauss_newton_hessian(x, parb, gb.shape[0])))
        self._pb_sizes = (len(gz), len(gt), len(go))
        self.build_time = time.perf_counter() - t0
        self.build_cpu = time.process_time() - c0

    def _obstacle_bounds(self, m: int, table_z: float, n_table: int) -> np.ndarray:
        """Lower bounds of ``n_table`` table rows and the obstacle rows of ``m`` spheres."""
        return np.concatenate([np.full(n_table, table_z),
                               np.ones(self.n_shapes * m), np.zeros(self.n_points * m)])

    def final_posture(self, theta0: np.ndarray, position: np.ndarray, rotation: np.ndarray,
                      shapes: Sequence[Obstacle], points: Sequence[Obstacle], *,
                      table_z: float, margin: float, guess: np.ndarray | None = None,
                      position_tol: float = 1e-3, rotation_tol: float = 1e-2,
                      symmetric: bool = True) -> PostureResult:
        """Solve Pa with eq. 9 (see :meth:`skills.posture.PostureSolver.final_posture`).

        ``shapes`` and ``points`` are the obstacles (:func:`split_obstacles`), as many
        as this solver was built for; ``table_z`` and ``margin`` in m; ``symmetric``
        accepts the half turn about the tip's z axis.
        """
        kin = self.kin
        th0 = np.clip(np.asarray(theta0, dtype=float), kin.lower, kin.upper)
        pt, rd = np.asarray(position, dtype=float), np.asarray(rotation, dtype=float)
        par = np.concatenate([th0, pt, rd.reshape(-1, order="F"), [margin],
                              _pack(shapes, points)])
        lo = self._obstacle_bounds(len(self.pa_idx), table_z, len(self.pa_idx))
        lbg = np.concatenate([np.zeros(6), [0.0, -1.5 if symmetric else 0.0], lo])
        ubg = np.concatenate([np.zeros(6), [1.5, 1.5], np.full(lo.shape, np.inf)])
        x0 = th0 if guess is None else np.clip(np.asarray(guess, dtype=float), kin.lower,
                                               kin.upper)
        base = solver_for(kin)

        def holds(sol: dict[str, Any]) -> bool:
            q = base._clip(np.asarray(sol["x"]).reshape(-1))
            ep, er = base._pose_errors(q, pt, rd, symmetric)
            viol = float(np.max(lbg[8:] - np.asarray(sol["g"]).reshape(-1)[8:], initial=0.0))
            return ep <= position_tol and er <= rotation_tol and viol <= 1e-6

        # Other SQP starts before IPOPT: the start posture itself (when warm-started
        # elsewhere) and the first joint turned to the target (skills.kinematics.aimed_start).
        starts = [] if guess is None else [th0]
        aimed = aimed_start(kin, th0, pt)
        starts += [] if aimed is None else [aimed]
        t0 = time.perf_counter()
        sol, method, _ = self._pa.solve(holds, starts, x0=x0, p=par, lbx=kin.lower,
                                        ubx=kin.upper, lbg=lbg, ubg=ubg)
        elapsed = time.perf_counter() - t0
        q = base._clip(np.asarray(sol["x"]).reshape(-1))
        ep, er = base._pose_errors(q, pt, rd, symmetric)
        ok = ep <= position_tol and er <= rotation_tol
        msg = "" if ok else (f"no solver found a collision-free final posture "
                             f"({self._pa.status}; tip error {ep * 1000:.1f} mm, {er:.3f} rad)")
        return PostureResult(q, ok, NLP, ep, er, elapsed, msg,
                             extra={"iterations": float(self._pa.iterations)}, solver=method)

    def bounce_posture(self, theta0: np.ndarray, thetaf: np.ndarray, min_heights: np.ndarray,
                       guess: np.ndarray, shapes: Sequence[Obstacle],
                       points: Sequence[Obstacle], *, table_z: float,
                       margin: float, cull: bool = True) -> PostureResult:
        """Solve Pb with eq. 13 (see :meth:`skills.posture.PostureSolver.bounce_posture`).

        Obstacles that stay more than :data:`PB_NEAR` beyond the margin from every
        arm sphere along both the direct path and the path through ``guess`` are
        left out (a broad phase): the program of the remaining count, with fewer
        rows, is solved instead. The caller checks the planned path exactly.
        """
        kin = self.kin
        th0, thf = np.asarray(theta0, dtype=float), np.asarray(thetaf, dtype=float)
        if cull:
            near_s, near_p = near_path(self.spheres, th0, thf, np.asarray(guess, dtype=float),
                                       shapes, points, margin + PB_NEAR)
            if (len(near_s), len(near_p)) != (self.n_shapes, self.n_points):
                solver = avoiding_solver_for(kin, self.spheres, len(near_s), len(near_p))
                return solver.bounce_posture(th0, thf, min_heights, guess, near_s, near_p,
                                             table_z=table_z, margin=margin, cull=False)
        heights = np.asarray(min_heights, dtype=float)
        k = len(kin.clearance_frames)
        if heights.shape != (k,):
            raise ValueError(f"min_heights: expected shape ({k},), got {heights.shape}")
        count = BOUNCE_SAMPLES // OBSTACLE_STRIDE
        lo = self._obstacle_bounds(len(self.spheres), table_z, len(self.arm_idx))
        # g holds the table rows of every sample, then the obstacle rows of every sample.
        n_t = len(self.arm_idx)
        lbg = np.concatenate([np.tile(heights, BOUNCE_SAMPLES), np.full(n_t * count, table_z),
                              np.tile(lo[n_t:], count)])
        lbx, ubx = sample_bounds(th0, thf, kin.lower, kin.upper, self.bounce_s, self.bounce_b)
        par = np.concatenate([th0, thf, [margin], _pack(shapes, points)])

        def holds(sol: dict[str, Any]) -> bool:
            return bool(np.min(np.asarray(sol["g"]).reshape(-1) - lbg) >= -1e-6)

        t0 = time.perf_counter()
        sol, method, solved = self._pb.solve(
            holds, x0=np.clip(guess, lbx, ubx), p=par, lbx=lbx, ubx=ubx, lbg=lbg,
            ubg=np.full(lbg.shape, np.inf))
        elapsed = time.perf_counter() - t0
        q = np.clip(np.asarray(sol["x"]).reshape(-1), lbx, ubx)
        msg = "" if solved else (f"no solver found a collision-free bounce posture "
                                 f"({self._pb.status})")
        return PostureResult(q, solved, NLP, solve_time=elapsed, message=msg, solver=method)


#: Pb leaves out obstacles farther than this (m) beyond the margin from the arm along both the
#: direct path and the path through the initial guess (see AvoidingSolver.bounce_posture).
PB_NEAR = 0.08
#: Instants (including both ends) at which near_path measures the two paths.
NEAR_SAMPLES = 11


def near_path(spheres: ArmSpheres, theta0: np.ndarray, thetaf: np.ndarray, guess: np.ndarray,
              shapes: Sequence[Obstacle], points: Sequence[Obstacle], reach: float
              ) -> tuple[list[Obstacle], list[Obstacle]]:
    """The ``shapes`` and ``points`` some arm sphere comes within ``reach`` (m) of.

    Measured by the exact signed distances (:func:`skills.collision.signed_distance`)
    at :data:`NEAR_SAMPLES` instants of the direct movement from ``theta0`` to
    ``thetaf`` and of the one bouncing through ``guess`` (all (n,) rad, seed 000 eq. 3-5).
    """
    taus = np.linspace(0.0, 1.0, NEAR_SAMPLES)
    qs = np.vstack([JointTrajectory(theta0, thetaf, 1.0).sample(taus)[0],
                    JointTrajectory(theta0, thetaf, 1.0, guess).sample(taus)[0]])
    cs = np.vstack([spheres.centers(q) for q in qs])
    radii = np.tile(spheres.radii, len(qs))

    def near(o: Obstacle) -> bool:
        return float(np.min(signed_distance(cs, radii, o))) < reach

    return [o for o in shapes if near(o)], [o for o in points if near(o)]


def _frames(kin: ArmKinematics, rot: list[ca.SX], pos: list[ca.SX],
            frames: Sequence[str]) -> list[tuple[ca.SX, ca.SX]]:
    """World (position, rotation) of ``frames`` from the joints' world poses ``rot``, ``pos``."""
    out = []
    for f in frames:
        frame = kin.model.frames[kin.frame_id(f)]
        j = frame.parentJoint
        out.append((pos[j] + rot[j] @ ca.SX(frame.placement.translation),
                    rot[j] @ ca.SX(frame.placement.rotation)))
    return out


def _centers(spheres: ArmSpheres, rot: list[ca.SX], pos: list[ca.SX]) -> list[ca.SX]:
    return [pos[int(j)] + rot[int(j)] @ ca.SX(c)
            for j, c in zip(spheres.joint_ids, spheres.local, strict=True)]


_FLIP = np.diag([-1.0, -1.0, 1.0])  # the half turn about the tip's z axis
#: Solves of Pa with a raised margin when the exact clearance of a solution falls short.
INFLATE_RETRIES = 2
#: Obstacles whose exact clearance at the unconstrained posture is below the margin plus this
#: (m) enter the constrained program; farther ones are only checked afterwards.
NEAR = 0.1


def collision_free_posture(kin: ArmKinematics, spheres: ArmSpheres, theta0: np.ndarray,
                           position: np.ndarray, rotation: np.ndarray,
                           obstacles: Sequence[Obstacle], *, table_z: float,
                           margin: float, reach_test: bool = True
                           ) -> tuple[PostureResult, Hit | None]:
    """Pa with the obstacle constraints (9): the posture and its closest approach (exact).

    The obstacle-free Pa is solved first (:mod:`skills.posture`). Its optimum is
    also the optimum of Pa with eq. 9 when it already keeps ``margin`` from every
    obstacle (a smaller feasible set containing the optimum), which is the common
    case; only otherwise is the constrained program solved, warm-started there,
    with the obstacles that came within ``margin + NEAR``.

    ``reach_test`` as for :meth:`skills.posture.PostureSolver.final_posture` (a pose out
    of the arm's reach fails before any solve).

    Returns
    -------
    PostureResult
        ``extra['clearance']`` is the exact clearance (m) at ``q``,
        ``extra['constrained']`` 1.0 when the program with eq. 9 was solved.
    Hit or None
        The closest sphere-obstacle pair at ``q`` (None without obstacles).
    """
    t0 = time.perf_counter()
    position, rotation = np.asarray(position, dtype=float), np.asarray(rotation, dtype=float)
    # Eq. 8 accepts either half turn of a parallel gripper. The spheres rigid with the tip
    # (hand, fingers, last link) sit where the tip pose puts them whatever the posture, and
    # they are not symmetric: a half turn where they come within the margin is excluded
    # before any solve, and with both excluded no posture satisfies eq. 9 (fail fast).
    turns = [rotation, rotation @ _FLIP]
    rigid = [tip_pose_hit(spheres, position, r, obstacles, table_z) for r in turns]
    clear = [h is None or h.clearance >= margin - 1e-4 for h in rigid]
    if not any(clear):
        first = rigid[0]
        assert first is not None
        q0 = np.clip(np.asarray(theta0, dtype=float), kin.lower, kin.upper)
        res = PostureResult(q0, False, NLP, message=f"at this grasp pose the gripper would hit: "
                                                    f"{first.message()}, and at the other half "
                                                    f"turn about its axis too")
        return _with(res, first, 0.0, time.perf_counter() - t0), first
    symmetric = all(clear)
    if not symmetric:
        rotation = turns[clear.index(True)]
    base = solver_for(kin).final_posture(theta0, position, rotation, symmetric=symmetric,
                                         reach_test=reach_test)
    if "reach_gap" in base.extra:  # out of reach: no posture at all, no obstacle to name
        return _with(base, None, 0.0, time.perf_counter() - t0), None
    hit = closest_hit(spheres, base.q, obstacles, table_z)
    if not base.success and not symmetric:
        blocked = rigid[clear.index(False)]
        assert blocked is not None
        base = replace(base, message=f"{base.message}; at the other half turn about its axis "
                                     f"the gripper would hit: {blocked.message()}")
    if not base.success or hit is None or hit.clearance >= margin - 1e-4:
        return _with(base, hit, 0.0, time.perf_counter() - t0), hit
    cs = spheres.centers(base.q)
    near = [o for o in obstacles
            if float(np.min(signed_distance(cs, spheres.radii, o))) < margin + NEAR]
    shapes, points = split_obstacles(near, cs)
    solver = avoiding_solver_for(kin, spheres, len(shapes), len(points))
    res = solver.final_posture(theta0, position, rotation, shapes, points, table_z=table_z,
                               margin=margin, guess=base.q, symmetric=symmetric)
    first = hit
    hit = closest_hit(spheres, res.q, obstacles, table_z)
    if not res.success:
        # Name what the posture nearest the start would hit, not the solver's tip error.
        res = replace(res, q=base.q, message=f"no final posture keeps {margin * 1000:.0f} mm "
                                             f"clear ("
                                             f"{_pa_status(solver)}): {first.message()}")
        return _with(res, first, 1.0, time.perf_counter() - t0), first
    # The superellipsoid bound lies inside the exact margin near a box's edges and corners
    # (up to a few mm): solve again with the margin raised by what the exact check missed.
    aim = margin
    for _ in range(INFLATE_RETRIES):
        if hit is None or hit.clearance >= margin - 1e-3:
            break
        aim += margin - hit.clearance + 1e-3
        again = solver.final_posture(theta0, position, rotation, shapes, points,
                                     table_z=table_z, margin=aim, guess=res.q,
                                     symmetric=symmetric)
        if not again.success:
            break
        res, hit = again, closest_hit(spheres, again.q, obstacles, table_z)
    if hit is not None and hit.clearance < margin - 1e-3:
        res = replace(res, success=False, message=f"no final posture keeps {margin * 1000:.0f} "
                                                  f"mm clear: {hit.message()}")
    return _with(res, hit, 1.0, time.perf_counter() - t0), hit


def _pa_status(solver: AvoidingSolver) -> str:
    """The solvers' return status of the solver's last Pa solve."""
    return solver._pa.status


def _with(res: PostureResult, hit: Hit | None, constrained: float,
          elapsed: float) -> PostureResult:
    extra = dict(res.extra, constrained=constrained,
                 clearance=np.inf if hit is None else hit.clearance)
    return replace(res, solve_time=elapsed, extra=extra)


_SOLVERS: dict[Hashable, AvoidingSolver] = {}


def avoiding_solver_for(kin: ArmKinematics, spheres: ArmSpheres, n_shapes: int,
                        n_points: int) -> AvoidingSolver:
    """The :class:`AvoidingSolver` of an arm for an obstacle count, built once per process."""
    key = (kin.key, id(spheres), n_shapes, n_points)
    out = _SOLVERS.get(key)
    if out is None:
        out = AvoidingSolver(kin, spheres, n_shapes, n_points)
        _SOLVERS[key] = out
    return out
