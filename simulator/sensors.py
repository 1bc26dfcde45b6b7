"""Simulated sensors (seed 003 §3.4.1): wrist force/torque, gripper, tactile, noise.

Pure numeric functions first (no PyBullet), then the readers that query a
world's client. Conventions:

* **Wrist wrench** (:func:`distal_wrench`): the force (N) and moment (N m)
  that the hand, with whatever it holds, exerts ON the arm at the wrist
  joint, in world axes, the moment taken about the wrist joint's origin. At
  rest with nothing held it is the hand's weight, ``f = (0, 0, -m_hand g)``;
  holding a mass ``m`` adds ``(0, 0, -m g)``. It is computed by Newton-Euler
  on the links distal of the wrist joint and the objects they carry (gravity,
  accelerations, and the contact forces from the rest of the world), as a
  real F/T sensor sees it (:func:`wrist_wrench`). PyBullet's own
  ``jointReactionForces`` were tried and rejected: in slow free motion (4 cm
  in 1 s) they were off by up to 6 N, and tilted at rest by 0.15 N. The
  accelerations are velocity differences over the last control period, so an
  impact shows up averaged over that period.
* **Gripper width**: sum of the finger joint positions (Panda: each finger
  slides its joint value away from the centre).
* **Tactile**: per tactile link, the force (N) its contacts with anything but
  its own robot model press into the pad, along the pad's normal: the sliding
  axis of the prismatic finger joint that carries the link
  (:func:`pad_normal_force`). A link on no prismatic finger joint reads the
  sum of its contacts' normal forces (:func:`contact_normal_force`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pybullet

from forethought.architecture.interfaces.geometry import GRAVITY, quat_to_matrix

if TYPE_CHECKING:
    from forethought.simulator.scene_builder import ArmHandles, GripperHandles

GRAVITY_VECTOR = np.array([0.0, 0.0, -GRAVITY])  # m/s^2, world frame


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of (..., 3) arrays; ``numpy.cross`` costs ~40 us a call on small inputs."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def distal_wrench(
    masses: np.ndarray,
    coms: np.ndarray,
    accelerations: np.ndarray,
    angular_momentum_rates: np.ndarray,
    contact_points: np.ndarray,
    contact_forces: np.ndarray,
    origin: np.ndarray,
    gravity: np.ndarray = GRAVITY_VECTOR,
) -> np.ndarray:
    """Wrench a chain of links exerts on its parent, by Newton-Euler.

    For links i with mass m_i, centre of mass c_i, acceleration a_i and rate of
    angular momentum about c_i dL_i, and external contact forces F_c at p_c:

    ``f = sum_i m_i (g - a_i) + sum_c F_c``,
    ``m = sum_i [(c_i - o) x m_i (g - a_i) - dL_i] + sum_c (p_c - o) x F_c``.

    Parameters
    ----------
    masses : numpy.ndarray
        (k,) kg.
    coms, accelerations : numpy.ndarray
        (k, 3) m and m/s^2, world frame.
    angular_momentum_rates : numpy.ndarray
        (k, 3) N m, ``I_i alpha_i + omega_i x I_i omega_i`` in world axes.
    contact_points, contact_forces : numpy.ndarray
        (c, 3) m and N: where and what the environment pushes on the links.
    origin : numpy.ndarray
        (3,) m, the point the moment is taken about (the wrist joint).
    gravity : numpy.ndarray
        (3,) m/s^2.

    Returns
    -------
    numpy.ndarray
        (6,) force N then moment N m, world axes.
    """
    loads = masses[:, None] * (gravity[None, :] - accelerations)
    force = loads.sum(axis=0) + contact_forces.sum(axis=0)
    moment = (
        cross3(coms - origin, loads).sum(axis=0)
        - angular_momentum_rates.sum(axis=0)
        + cross3(contact_points - origin, contact_forces).sum(axis=0)
    )
    return np.concatenate([force, moment])


def gaussian(values: np.ndarray, std: float, rng: np.random.Generator | None) -> np.ndarray:
    """``values + N(0, std)`` elementwise; unchanged when ``std == 0`` or ``rng`` is None.

    ``values`` keeps its shape; the draw order is row-major, so a fixed call
    sequence gives fixed noise for a seeded generator.
    """
    if std <= 0.0 or rng is None:
        return values
    return values + rng.normal(0.0, std, size=np.shape(values))


# --------------------------------------------------------------------------- readers


def contact_normal_force(client: Any, body: int, link: int) -> float:
    """Sum of the normal forces (N) on ``link`` of ``body`` from anything but ``body`` itself.

    ``math.fsum``: after a restore PyBullet may list the same contacts in
    another order, and a plain sum would then differ in the last bit.
    """
    return math.fsum(
        c[9] for c in client.getContactPoints(bodyA=body, linkIndexA=link) if c[2] != body
    )


def pad_axis(client: Any, body: int, link: int, joints: Sequence[int]) -> np.ndarray | None:
    """Unit sliding axis (3,), world frame, of the prismatic joint in ``joints`` that carries
    ``link`` (the link's own joint or its nearest such ancestor); None when there is none.

    PyBullet gives a joint's axis in its child link's URDF frame.
    """
    j = link
    while j >= 0:
        info = client.getJointInfo(body, j)
        if j in joints and info[2] == pybullet.JOINT_PRISMATIC:
            frame = client.getLinkState(body, j, computeForwardKinematics=1)[5]
            axis = quat_to_matrix(frame) @ np.asarray(info[13], dtype=float)
            return np.asarray(axis / np.linalg.norm(axis))
        j = int(info[16])  # the parent link
    return None


def pad_normal_force(client: Any, body: int, link: int, axis: np.ndarray) -> float:
    """Force (N) the contacts of ``link`` (with anything but ``body``) press along ``axis``.

    Each contact's whole force on the link (normal plus both friction forces)
    projected on the pad's normal ``axis`` (3,), summed, magnitude. Why not
    the reported normal forces (:func:`contact_normal_force`): Bullet keeps a
    contact point's normal in world axes from the step it was created, so when
    a hand holding an object turns (a carry that yaws it by 45 degrees), the
    points that persist push along
    stale normals and friction makes up the rest: the summed normal forces fell
    from 18.5 to 13.6 N with the finger motors still holding 18.7 N (can on
    iiwa_wsg50, issue 7), differently in belief and reality. Along the pad's
    axis the reading stays the force the finger squeezes with (18.7 N there).
    ``math.fsum`` as in :func:`contact_normal_force`.
    """
    a = np.asarray(axis, dtype=float)
    total = math.fsum(
        c[9] * float(np.dot(c[7], a)) + c[10] * float(np.dot(c[11], a))
        + c[12] * float(np.dot(c[13], a))
        for c in client.getContactPoints(bodyA=body, linkIndexA=link) if c[2] != body
    )
    return abs(total)


def link_velocities(client: Any, h: ArmHandles) -> np.ndarray:
    """(k, 6) linear (m/s, of the centre of mass) and angular (rad/s) velocities, distal links."""
    if not h.distal.links:
        return np.zeros((0, 6))
    states = client.getLinkStates(
        h.body, h.distal.links, computeLinkVelocity=1, computeForwardKinematics=1
    )
    return np.array([(*s[6], *s[7]) for s in states])


def body_velocity(client: Any, body: int) -> np.ndarray:
    """(6,) linear (m/s) and angular (rad/s) velocity of a single-link body."""
    v, w = client.getBaseVelocity(body)
    return np.array([*v, *w])


@dataclass
class _Payload:
    """Bodies whose weight and motion load the wrist; the contact part is a ContactLoad."""

    masses: list[float] = field(default_factory=list)
    coms: list[np.ndarray] = field(default_factory=list)
    accelerations: list[np.ndarray] = field(default_factory=list)
    momentum_rates: list[np.ndarray] = field(default_factory=list)

    def add_body(
        self,
        mass: float,
        com: np.ndarray,
        orientation: Any,
        inertia: np.ndarray,
        vel: np.ndarray,
        acc: np.ndarray,
    ) -> None:
        r = quat_to_matrix(orientation)
        omega = vel[3:]
        # I_world x = R (I_body * (R^T x)); no 3x3 products needed.
        i_alpha = r @ (inertia * (r.T @ acc[3:]))
        i_omega = r @ (inertia * (r.T @ omega))
        self.masses.append(mass)
        self.coms.append(com)
        self.accelerations.append(acc[:3])
        self.momentum_rates.append(i_alpha + cross3(omega, i_omega))

    def wrench(self, origin: np.ndarray) -> np.ndarray:
        def arr(rows: list[np.ndarray]) -> np.ndarray:
            return np.array(rows) if rows else np.zeros((0, 3))

        return distal_wrench(
            np.array(self.masses),
            arr(self.coms),
            arr(self.accelerations),
            arr(self.momentum_rates),
            np.zeros((0, 3)),
            np.zeros((0, 3)),
            origin,
        )


@dataclass(frozen=True)
class ContactLoad:
    """The contact part of a wrist's load: what the rest of the world pushes on its payload.

    ``force`` (3,) N and ``moment`` (3,) N m about the WORLD origin (so that loads
    sampled while the hand moves can be averaged and then taken about the wrist's
    final position), and ``carried``: the object bodies that count as payload
    (their weight and acceleration enter the wrench, see :func:`wrist_wrench`).
    """

    force: np.ndarray
    moment: np.ndarray
    carried: tuple[int, ...]


def contact_load(
    client: Any, h: ArmHandles, objects: frozenset[int], robots: frozenset[int]
) -> ContactLoad:
    """The contact forces on arm ``h``'s payload now (the classification of :func:`wrist_wrench`).

    Contacts of the distal links with anything but their own robot model and
    the objects (the table, another robot) count as they are reported; an
    object touching the distal links is carried unless it also touches another
    link of this robot or any other robot (``robots``, body ids), in which case
    its contacts with the distal links count instead; a carried object's own
    contacts with the world (not with this robot) count.
    """
    distal = set(h.distal.links)
    points: list[Any] = []
    carried: list[int] = []
    touching: dict[int, list[Any]] = {}
    # One query for the whole model, filtered to the distal links: this runs every physics
    # step, and one call costs less than one per link.
    for c in client.getContactPoints(bodyA=h.body):
        if c[3] not in distal:
            continue
        if c[2] in objects:
            touching.setdefault(c[2], []).append(c)
        elif c[2] != h.body:
            points.append(c)
    for body, finger_contacts in touching.items():
        others = client.getContactPoints(bodyA=body)
        shared = any(
            (c[2] == h.body and c[4] not in distal) or (c[2] != h.body and c[2] in robots)
            for c in others
        )
        if shared:  # also held by something else: fall back to the reported contact forces
            points += finger_contacts
            continue
        carried.append(body)
        points += [c for c in others if c[2] != h.body]
    force = np.zeros(3)
    moment = np.zeros(3)
    if points:
        # Normal (from B to A) plus the two friction forces of each contact point on A.
        f = np.array([c[9] * np.asarray(c[7]) + c[10] * np.asarray(c[11])
                      + c[12] * np.asarray(c[13]) for c in points])
        at = np.array([c[5] for c in points], dtype=float)
        force = f.sum(axis=0)
        moment = cross3(at, f).sum(axis=0)
    return ContactLoad(force, moment, tuple(carried))


def mean_contact_load(loads: Sequence[ContactLoad]) -> ContactLoad:
    """The average of contact loads sampled at equal time steps; ``carried`` of the last one.

    Averaged over the physics steps of a control period, the contact forces
    match the period-averaged accelerations :func:`wrist_wrench` uses, so the
    wrench is the mean force the arm exerted on its payload over that period
    (a real F/T sensor's low-pass filter) rather than a sample of the solver's
    last step, whose contact forces flicker from step to step in a pressed
    contact.
    """
    if not loads:
        raise ValueError("mean_contact_load: expected at least one load, got none")
    return ContactLoad(
        np.mean([c.force for c in loads], axis=0),
        np.mean([c.moment for c in loads], axis=0),
        loads[-1].carried,
    )


def wrist_wrench(
    client: Any,
    h: ArmHandles,
    dt: float,
    previous_links: np.ndarray | None,
    previous_objects: Mapping[int, np.ndarray] | None,
    objects: frozenset[int],
    robots: frozenset[int],
    contacts: ContactLoad | None = None,
) -> np.ndarray:
    """(6,) wrist wrench (module docstring) of arm ``h``.

    The payload is the distal links plus every object (body ids ``objects``)
    that touches them and no other robot link (``robots``: robot body ids, all
    the robot models of the world, so that an object held by two arms loads
    neither through its weight but each through its finger contacts). PyBullet's
    reported friction between fingers and a carried object lags the
    motion (2 N too much at 4 cm/s), so a carried object enters through its
    weight and acceleration instead, and only its contacts with the rest of the
    world (a table it is pressed onto) through their reported forces. An object
    merely near the fingers and resting on the table adds ``m g`` and the
    table's ``-m g``: nothing. Objects' inertial frames are their base frames
    (true for the shapes :mod:`simulator.scene_builder` builds).

    Accelerations are velocity differences over ``dt`` s from
    ``previous_links`` (k, 6) and ``previous_objects`` (body -> (6,)); None
    (after a teleport) counts as unaccelerated. ``contacts`` is the contact
    part averaged over that same interval (:func:`mean_contact_load`); None
    samples it now (:func:`contact_load`).
    """
    d = h.distal
    if contacts is None:
        contacts = contact_load(client, h, objects, robots)
    states = client.getLinkStates(
        h.body, d.links, computeLinkVelocity=1, computeForwardKinematics=1
    )
    load = _Payload()
    for i, s in enumerate(states):
        vel = np.array([*s[6], *s[7]])
        acc = np.zeros(6) if previous_links is None else (vel - previous_links[i]) / dt
        load.add_body(float(d.masses[i]), np.asarray(s[0]), s[1], d.inertias[i], vel, acc)
    for body in contacts.carried:
        pos, orn = client.getBasePositionAndOrientation(body)
        info = client.getDynamicsInfo(body, -1)
        vel = body_velocity(client, body)
        prev = None if previous_objects is None else previous_objects.get(body)
        acc = np.zeros(6) if prev is None else (vel - prev) / dt
        load.add_body(float(info[0]), np.asarray(pos), orn, np.asarray(info[2]), vel, acc)
    origin = np.asarray(states[0][4])  # the wrist child link's frame origin
    wrench = load.wrench(origin)
    # Moments about the world origin, taken about the wrist: sum (p - o) x F = M_0 - o x F.
    wrench[:3] += contacts.force
    wrench[3:] += contacts.moment - cross3(origin, contacts.force)
    return wrench


def read_arm(
    client: Any,
    h: ArmHandles,
    dt: float,
    previous_links: np.ndarray | None,
    previous_objects: Mapping[int, np.ndarray] | None,
    objects: frozenset[int],
    robots: frozenset[int],
    contacts: ContactLoad | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Noise-free ``(q, dq, tau, wrist_wrench)`` of one arm: (n,), (n,), (n,), (6,).

    One ``getJointStates`` call for the joints; the other arguments as in
    :func:`wrist_wrench`. No wrist joint: zero wrench.
    """
    js = client.getJointStates(h.body, h.joints)
    q = np.array([s[0] for s in js])
    dq = np.array([s[1] for s in js])
    tau = np.array([s[3] for s in js])
    wrench = (
        wrist_wrench(client, h, dt, previous_links, previous_objects, objects, robots,
                     contacts)
        if h.distal.links
        else np.zeros(6)
    )
    return q, dq, tau, wrench


def read_gripper(client: Any, g: GripperHandles) -> tuple[float, float, float, np.ndarray]:
    """Noise-free ``(width m, velocity m/s, effort N, tactile N (k,))`` of one gripper.

    Width and velocity are sums over the finger joints; effort is the mean
    absolute finger motor force (seed 003 §3.4.1's 'current' sensor).
    """
    js = client.getJointStates(g.body, g.joints)
    width = float(sum(s[0] for s in js))
    vel = float(sum(s[1] for s in js))
    effort = float(np.mean([abs(s[3]) for s in js]))
    tactile = np.zeros(len(g.tactile_links))
    for i, link in enumerate(g.tactile_links):
        axis = pad_axis(client, g.body, link, g.joints)
        tactile[i] = (contact_normal_force(client, g.body, link) if axis is None
                      else pad_normal_force(client, g.body, link, axis))
    return width, vel, effort, tactile
