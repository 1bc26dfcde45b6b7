"""The PyBullet world: the "real world" stand-in and the belief world's engine.

:class:`PhysicsWorld` implements :class:`~architecture.interfaces.RobotInterface`
in-process. The simulator serves one (with sensor noise and a scenario's
hidden differences) over the bus; the world model builds its belief on
another (noise-free), so belief and reality run identical physics code.

Seed 003 §3.4: the simulated robot must look to the controller exactly like
the real one. Commands pass the control arbitrator (:mod:`simulator.arbitrator`),
then go to simulated actuators (PyBullet joint motors); the simulated sensors
(:mod:`simulator.sensors`) report time, joint state, wrist wrench, gripper
position/velocity/current and tactile forces.

Actuators. Arm joints: ``POSITION_CONTROL`` with the controller's gains and the
arm's effort limits as motor forces. Gripper: the two finger joints are coupled
by a ``JOINT_GEAR`` constraint (gear ratio -1, as pybullet's
``panda_sim_grasp.py``) and each is driven in ``POSITION_CONTROL`` toward
``width / n_fingers`` with the commanded force as its motor force limit and
``speed / n_fingers`` as its velocity limit, so closing on an object holds a
grip force equal to the commanded force.

Determinism: a fresh world given the same command sequence gives bit-identical
states, and :meth:`PhysicsWorld.restore` continues bit-identically
(tests/test_physics_world.py). The noise generator is not part of a snapshot.

The world is split by concept into mixins of :class:`PhysicsWorld`: object
truth access, edits and pushes (:meth:`PhysicsWorld.object_pose`,
``set_object_dynamics``, ``remove_object``, ``apply_push``, ...) in
:mod:`simulator.objects`, the contact queries (:meth:`PhysicsWorld.contacts`,
``held_objects``) in :mod:`simulator.contacts`, the snapshots
(:meth:`PhysicsWorld.save`, ``restore``, ``discard``, ``snapshot``) in
:mod:`simulator.snapshots`; the record of one object is
:class:`simulator.bodies.ObjectBody`.
"""

from __future__ import annotations

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from forethought.architecture.interfaces import (
    ArmState,
    EmbodimentSpec,
    GripperCommand,
    GripperState,
    ObjectObservation,
    ObjectSpec,
    Pose,
    Push,
    RobotCommand,
    RobotState,
    SceneSpec,
    SensorNoise,
)
from forethought.architecture.interfaces.errors import InputError, did_you_mean
from forethought.simulator.arbitrator import (
    ControlArbitrator,
    send_arm_targets,
    send_gripper_command,
)
from forethought.simulator.bodies import ObjectBody
from forethought.simulator.contacts import ContactsMixin
from forethought.simulator.objects import ObjectsMixin
from forethought.simulator.quiet import quiet_c_output
from forethought.simulator.scene_builder import (
    ArmHandles,
    build_marker,
    build_object,
    build_table,
    configure_engine,
    load_robot_model,
    resolve_robot,
)
from forethought.simulator.sensors import (
    ContactLoad,
    body_velocity,
    contact_load,
    gaussian,
    link_velocities,
    mean_contact_load,
    read_arm,
    read_gripper,
)
from forethought.simulator.snapshots import RawReading, SavedState, SnapshotsMixin

#: Objects whose centre is below this height (m) are out of the camera's view.
VISIBLE_MIN_Z = -0.05
#: position_std a noise-free vision sensor reports, m.
VISION_STD_FLOOR = 1e-3
#: Where removed objects are parked, m below the table; they are static and collide with nothing.
PARK_DEPTH = 10.0


def vision_seed(rng: np.random.Generator) -> np.random.SeedSequence:
    """The key of a world's vision noise: a child of ``rng``'s seed sequence.

    Spawning a child does not advance ``rng``: the other sensors' noise stays
    what it was for the seed. A generator without a seed sequence gives one
    64-bit draw instead (at construction, so still a function of the seed).
    """
    seq = rng.bit_generator.seed_seq
    if isinstance(seq, np.random.SeedSequence):
        return seq.spawn(1)[0]
    return np.random.SeedSequence(int(rng.integers(2**63)))


def vision_noise(seed: np.random.SeedSequence | None, reading: int, n_objects: int,
                 std: float) -> np.ndarray:
    """Vision's position noise for the physics reading number ``reading``.

    A pure function of ``(seed, reading)``: the generator is the child of
    ``seed`` numbered ``reading`` (its spawn key extended by it), so the noise
    of a reading does not depend on how many readings were observed before
    it, nor on how often this one is. Row ``i`` is the same whatever
    ``n_objects`` is (draws are row-major), so adding an object later leaves
    the others' noise as it was.

    Parameters
    ----------
    seed : numpy.random.SeedSequence or None
        The world's vision key (:func:`vision_seed`); ``None``: noise-free.
    reading : int
        Which reading: the physics step count, >= 0.
    n_objects : int
        Rows wanted, one per object.
    std : float
        m, standard deviation of each coordinate's noise; <= 0: noise-free.

    Returns
    -------
    numpy.ndarray, shape (n_objects, 3)
        m, to add to each object's true position (x, y, z).
    """
    if seed is None or std <= 0.0:
        return np.zeros((n_objects, 3))
    child = np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, int(reading)))
    return np.random.default_rng(child).normal(0.0, std, size=(n_objects, 3))


def _copy_state(state: RobotState, time: float) -> RobotState:
    """A copy the caller may change without touching the cached reading."""
    return RobotState(
        time=time,
        arms={
            n: ArmState(q=a.q.copy(), dq=a.dq.copy(), tau=a.tau.copy(),
                        wrist_wrench=a.wrist_wrench.copy())
            for n, a in state.arms.items()
        },
        grippers={
            n: GripperState(g.width, g.velocity, g.effort, tuple(g.tactile))
            for n, g in state.grippers.items()
        },
    )


class PhysicsWorld(ObjectsMixin, ContactsMixin, SnapshotsMixin):
    """One PyBullet world: table, robot, objects, markers; a RobotInterface.

    Parameters
    ----------
    embodiment : EmbodimentSpec
        Robot models (absolute URDF paths), arms, grippers, controller, workcell.
    scene : SceneSpec
        Objects (dynamic bodies) and markers (visual only).
    noise : SensorNoise or None
        Sensor noise; ``None`` means noise-free sensors (the belief).
    rng : numpy.random.Generator or None
        Source of the noise; required when any of ``noise``'s deviations is > 0.
    gui : bool
        Open PyBullet's GUI (at most one per process) instead of ``DIRECT``.

    Attributes
    ----------
    client : BulletClient
        This world's own PyBullet connection.
    arbitrator : ControlArbitrator
        Checks every command; holds the motor targets (``targets``, ``grippers``).
    table : int
        Body id of the table; ``markers`` maps marker names to body ids.

    Besides the RobotInterface and the truth access the world model uses, it
    offers :meth:`remove_object`, :meth:`tip_pose` and :meth:`arm_handles`
    (PyBullet indices, for tests and tools). Not thread-safe: one caller at a time.
    A :meth:`read_state` before the first step reports zero joint torques
    (PyBullet has not computed any yet).
    """

    def __init__(
        self,
        embodiment: EmbodimentSpec,
        scene: SceneSpec,
        *,
        noise: SensorNoise | None = None,
        rng: np.random.Generator | None = None,
        gui: bool = False,
    ) -> None:
        if (
            noise is not None
            and rng is None
            and max(noise.vision_position, noise.joint_position, noise.force) > 0.0
        ):
            raise ValueError(
                f"PhysicsWorld: noise {noise} needs an rng (numpy.random.Generator), got None"
            )
        self.embodiment = embodiment
        self.scene = scene
        self.noise = noise
        self.rng = rng
        with quiet_c_output():
            self.client = BulletClient(connection_mode=pybullet.GUI if gui else pybullet.DIRECT)
        self._closed = False
        self._physics_dt = embodiment.controller.physics_dt
        self._substeps = embodiment.controller.control_substeps
        self._objects: dict[str, ObjectBody] = {}
        self._by_body: dict[int, str] = {}
        self._removed: set[str] = set()
        self._unforeseen: dict[str, ObjectSpec] = {}  # added with seen_within
        # Vision noise is a function of the physics reading (vision_noise), keyed by a
        # child of rng's seed: reading it, however often, draws nothing from rng.
        self._vision_seed = None if rng is None else vision_seed(rng)
        self._pushes: list[tuple[int, Push]] = []
        self._steps = 0
        self._saved: dict[int, SavedState] = {}
        self._raw: RawReading | None = None
        # The noisy reading of the current _raw (identity-checked), drawn once.
        self._noisy: tuple[RawReading, RobotState] | None = None
        self._seen: tuple[RawReading, dict[str, ObjectObservation]] | None = None
        # Velocities of the distal links (per arm) and of the objects (per body) one
        # control period before the last step ended, for the wrist sensor's
        # accelerations; None after a teleport or a restore.
        self._previous_velocities: dict[str, np.ndarray] | None = None
        self._previous_object_velocities: dict[int, np.ndarray] | None = None
        # The wrist payloads' contact loads averaged over the physics steps of that same
        # period (per arm with a wrist sensor); None once the world was edited since.
        self._period_contacts: dict[str, ContactLoad] | None = None
        self.arbitrator = ControlArbitrator(embodiment)
        try:
            self._build(embodiment, scene)
        except BaseException:
            self.close()
            raise

    def _build(self, embodiment: EmbodimentSpec, scene: SceneSpec) -> None:
        configure_engine(self.client, embodiment.controller)
        self.table = build_table(self.client, embodiment.workcell)
        bodies = {m.name: load_robot_model(self.client, m) for m in embodiment.models}
        self._robot_bodies = frozenset(bodies.values())
        self._arms, self._grippers, self._link_labels = resolve_robot(
            self.client, embodiment, bodies
        )
        self._wrist_arms = tuple(a for a, h in self._arms.items() if h.distal.links)
        reserved = {"table", *self._link_labels.values()}
        self._reserved = reserved
        for spec in scene.objects:
            self._add_body(spec, fixed=False, seen_within=None)
        self.markers = {m.name: build_marker(self.client, m) for m in scene.markers}
        for name, arm in self._arms.items():
            self.set_arm_joints(name, arm.spec.home)
        for name, g in self._grippers.items():
            self.set_gripper_width(name, g.spec.max_width)

    def _add_body(self, spec: ObjectSpec, fixed: bool, seen_within: float | None) -> int:
        if spec.name in self._objects or spec.name in self._reserved:
            raise InputError(
                f"scene: object name '{spec.name}' is used twice or reserved "
                f"({', '.join(sorted(self._reserved))})"
            )
        body = build_object(self.client, spec, fixed=fixed)
        park = (0.0, 0.0, -PARK_DEPTH - len(self._objects))
        self._objects[spec.name] = ObjectBody(spec.name, body, 0.0 if fixed else spec.mass,
                                              park, seen_within)
        self._by_body[body] = spec.name
        return body

    def add_object(self, spec: ObjectSpec, *, fixed: bool = True,
                   seen_within: float | None = None) -> None:
        """Add an object to the world now: ``fixed`` in place (static) or dynamic.

        ``seen_within`` (m) makes it an object the task does not declare:
        :meth:`observe_objects` reports it, with its shape and size, only while
        a robot link is at most that far from it (reality's unforeseen
        obstacles); None: an object like the declared ones (the belief adding
        one it was shown). PyBullet cannot restore a snapshot taken with
        another set of bodies, so no snapshot may be held (RuntimeError).
        """
        if self._saved:
            raise RuntimeError(
                f"add_object('{spec.name}'): {len(self._saved)} snapshot(s) are held "
                f"({sorted(self._saved)}); adopt or discard them first, a snapshot of "
                "another set of bodies cannot be restored")
        if seen_within is not None and not (np.isfinite(seen_within) and seen_within >= 0.0):
            raise ValueError(f"add_object('{spec.name}'): seen_within: expected a finite "
                             f"distance >= 0 m, got {seen_within}")
        self._add_body(spec, fixed, seen_within)
        if seen_within is not None:
            self._unforeseen[spec.name] = spec
        self._raw = None
        self._forget_velocities()

    def overlaps(self, name: str, tolerance: float = 1e-3) -> list[str]:
        """What the object ``name`` penetrates by more than ``tolerance`` m: other objects'
        names and "robot" (for checking a scenario's obstacles where they are built)."""
        body = self._object(name).body
        out = []
        others = [(n, o.body) for n, o in self._objects.items()
                  if n != name and n not in self._removed]
        others += [("robot", b) for b in sorted(self._robot_bodies)]
        others.append(("table", self.table))
        for other, b in others:
            pts = self.client.getClosestPoints(bodyA=body, bodyB=b, distance=0.0)
            if any(p[8] < -tolerance for p in pts) and other not in out:
                out.append(other)
        return out

    def _near_robot(self, body: int, within: float) -> bool:
        """Whether a robot link is at most ``within`` m from ``body`` (PyBullet closest points)."""
        return any(self.client.getClosestPoints(bodyA=body, bodyB=b, distance=within)
                   for b in self._robot_bodies)

    # ------------------------------------------------------------------ RobotInterface

    @property
    def control_dt(self) -> float:
        return self._physics_dt * self._substeps

    @property
    def time(self) -> float:
        """Simulated seconds since construction."""
        return self._steps * self._physics_dt

    def read_state(self) -> RobotState:
        """The sensors' reading now: the same reading until the world changes.

        Noise is drawn once per reading of the physics (after each step or
        teleport), not per call, so how often anyone reads (the executor, a
        watcher on the bus) cannot change an episode.
        """
        raw = self._read_raw()
        if self._noisy is None or self._noisy[0] is not raw:
            self._noisy = (raw, self._add_noise(raw))
        return _copy_state(self._noisy[1], self.time)

    def _add_noise(self, raw: RawReading) -> RobotState:
        nz = self.noise
        arms = {}
        for name, (q, dq, tau, wrench) in raw.arms.items():
            if nz is not None:
                q = gaussian(q, nz.joint_position, self.rng)
                wrench = gaussian(wrench, nz.force, self.rng)
            arms[name] = ArmState(q=q, dq=dq, tau=tau, wrist_wrench=wrench)
        grippers = {}
        for name, (width, vel, effort, tactile) in raw.grippers.items():
            if nz is not None and nz.force > 0.0:
                # A normal force cannot be negative: noise is clipped at zero.
                tactile = np.maximum(gaussian(tactile, nz.force, self.rng), 0.0)
            grippers[name] = GripperState(
                width=width, velocity=vel, effort=effort, tactile=tuple(float(t) for t in tactile)
            )
        return RobotState(time=self.time, arms=arms, grippers=grippers)

    def step(self, command: RobotCommand | None, n: int = 1) -> RobotState:
        """Check and apply ``command`` (None: hold), advance ``n`` control periods, read sensors."""
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"PhysicsWorld.step: n must be an int >= 1, got {n!r}")
        if command is not None:
            measured = {a: self._measured_q(a) for a in command.arms if a in self._arms}
            self.arbitrator.check(command, measured)
            for a in command.arms:
                self._send_arm(a)
            for a in command.grippers:
                self._send_gripper(a)
        self._raw = None
        for period in range(int(n)):
            last = period == n - 1
            if last:
                self._record_velocities()
            loads: dict[str, list[ContactLoad]] = {a: [] for a in self._wrist_arms}
            for _ in range(self._substeps):
                self._apply_pushes()
                self.client.stepSimulation()
                self._steps += 1
                if last:
                    for a, samples in loads.items():
                        samples.append(self._contact_load(a))
            if last:
                self._period_contacts = {a: mean_contact_load(v) for a, v in loads.items()}
        return self.read_state()

    def observe_objects(self) -> dict[str, ObjectObservation]:
        """Vision: every declared object; noisy position, exact orientation; hidden: invisible.

        Like :meth:`read_state`, one noisy observation per reading of the physics. Its
        noise is a function of the physics step count alone (:func:`vision_noise`):
        any number of observations, by anyone, at any time, draws nothing from the
        world's generator, so reads never change an episode (issue 9).
        """
        raw = self._read_raw()
        if self._seen is None or self._seen[0] is not raw:
            self._seen = (raw, self._look())
        return dict(self._seen[1])

    def _look(self) -> dict[str, ObjectObservation]:
        std = self.noise.vision_position if self.noise is not None else 0.0
        # One row per object ever added, in the order added: whether an object is seen,
        # hidden or removed leaves every other object's noise as it is.
        noise = vision_noise(self._vision_seed, self._steps, len(self._objects), std)
        out = {}
        for row, (name, obj) in enumerate(self._objects.items()):
            shape, size = None, None
            if obj.seen_within is not None:
                # An object the task does not declare: vision knows of it only while it
                # sees it, and then reports what it makes of it (shape and size).
                if name in self._removed or not self._near_robot(obj.body, obj.seen_within):
                    continue
                spec = self._unforeseen[name]
                shape, size = spec.shape, spec.size
            pose = None if name in self._removed else self._pose_of(obj.body)
            if pose is None or pose.position[2] < VISIBLE_MIN_Z:
                out[name] = ObjectObservation(name, False, None, max(std, VISION_STD_FLOOR))
                continue
            p = np.array(pose.position) + noise[row]
            seen = Pose((float(p[0]), float(p[1]), float(p[2])), pose.orientation)
            out[name] = ObjectObservation(name, True, seen, max(std, VISION_STD_FLOOR),
                                          shape, size)
        return out

    # ------------------------------------------------------------------ truth access: robot

    def arm_handles(self, arm: str) -> ArmHandles:
        """PyBullet body and indices of an arm (for tests, IK seeds, debugging)."""
        if arm not in self._arms:
            raise KeyError(f"unknown arm '{arm}'{did_you_mean(arm, self._arms)}")
        return self._arms[arm]

    def tip_pose(self, arm: str) -> Pose:
        """World pose of the arm's ``tip_frame`` link (its URDF frame)."""
        h = self.arm_handles(arm)
        s = self.client.getLinkState(h.body, h.tip_link, computeForwardKinematics=True)
        p, o = s[4], s[5]
        return Pose((p[0], p[1], p[2]), (o[0], o[1], o[2], o[3]))

    def set_arm_joints(self, arm: str, q: np.ndarray | tuple[float, ...]) -> None:
        """Teleport an arm's joints to ``q`` (rad) at rest; motor targets follow."""
        h = self.arm_handles(arm)
        qa = np.asarray(q, dtype=float).reshape(-1)
        if qa.shape != (len(h.joints),) or not np.isfinite(qa).all():
            raise ValueError(
                f"set_arm_joints('{arm}'): expected {len(h.joints)} finite values, got {q!r}"
            )
        for j, v in zip(h.joints, qa, strict=True):
            self.client.resetJointState(h.body, j, float(v), 0.0)
        self.arbitrator.reset_arm(arm, qa)
        self._send_arm(arm)
        self._raw = None
        self._forget_velocities()

    def set_gripper_width(self, arm: str, width: float) -> None:
        """Teleport the fingers to ``width`` (m) at rest; the gripper's target follows."""
        if arm not in self._grippers:
            raise KeyError(f"arm '{arm}' has no gripper{did_you_mean(arm, self._grippers)}")
        g = self._grippers[arm]
        if not g.spec.min_width <= width <= g.spec.max_width:
            raise ValueError(
                f"set_gripper_width('{arm}'): width {width} m outside "
                f"[{g.spec.min_width}, {g.spec.max_width}] m"
            )
        for j in g.joints:
            self.client.resetJointState(g.body, j, width / len(g.joints), 0.0)
        self.arbitrator.reset_gripper_width(arm, float(width))
        self._send_gripper(arm)
        self._raw = None
        self._forget_velocities()

    def set_gripper_force(self, arm: str, force: float) -> None:
        """Keep the gripper's width and speed command but push with ``force`` (N).

        For a belief taking up the squeeze its real gripper was given while
        acting (a grip watch re-squeezing a heavier load than believed).
        """
        if arm not in self._grippers:
            raise KeyError(f"arm '{arm}' has no gripper{did_you_mean(arm, self._grippers)}")
        g = self._grippers[arm]
        if not 0.0 < force <= g.spec.max_force:
            raise ValueError(f"set_gripper_force('{arm}'): force {force} N outside "
                             f"(0, {g.spec.max_force}] N")
        c = self.arbitrator.grippers[arm]
        self.arbitrator.grippers[arm] = GripperCommand(c.width, c.speed, float(force))
        self._send_gripper(arm)

    def _measured_q(self, arm: str) -> np.ndarray:
        h = self._arms[arm]
        return np.array([s[0] for s in self.client.getJointStates(h.body, h.joints)])

    # ------------------------------------------------------------------ actuators

    def _send_arm(self, arm: str) -> None:
        send_arm_targets(
            self.client, self._arms[arm], self.arbitrator.targets[arm], self.embodiment.controller
        )

    def _send_gripper(self, arm: str) -> None:
        send_gripper_command(
            self.client,
            self._grippers[arm],
            self.arbitrator.grippers[arm],
            self.embodiment.controller,
        )

    def _send_all(self) -> None:
        for a in self._arms:
            self._send_arm(a)
        for a in self._grippers:
            self._send_gripper(a)

    # ------------------------------------------------------------------ sensors

    def _record_velocities(self) -> None:
        self._previous_velocities = {
            a: link_velocities(self.client, h) for a, h in self._arms.items()
        }
        self._previous_object_velocities = {b: body_velocity(self.client, b) for b in self._by_body}

    def _forget_velocities(self) -> None:
        self._previous_velocities = None
        self._previous_object_velocities = None
        self._period_contacts = None

    def _contact_load(self, arm: str) -> ContactLoad:
        return contact_load(
            self.client, self._arms[arm], frozenset(self._by_body), self._robot_bodies
        )

    def _read_raw(self) -> RawReading:
        if self._raw is not None:
            return self._raw
        prev = self._previous_velocities or {}
        contacts = self._period_contacts or {}
        objects = frozenset(self._by_body)
        arms = {
            name: read_arm(
                self.client,
                h,
                self.control_dt,
                prev.get(name),
                self._previous_object_velocities,
                objects,
                self._robot_bodies,
                contacts.get(name),
            )
            for name, h in self._arms.items()
        }
        grippers = {name: read_gripper(self.client, g) for name, g in self._grippers.items()}
        self._raw = RawReading(arms, grippers)
        return self._raw

    def close(self) -> None:
        """Disconnect the client (idempotent)."""
        if not self._closed:
            self._closed = True
            self.client.disconnect()

    def __enter__(self) -> PhysicsWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["PhysicsWorld"]
