"""Executed clearance: how close the robot came to what it should not touch (issue 7).

Measured in a :class:`~simulator.physics.PhysicsWorld` (the acting world) with
PyBullet's ``getClosestPoints`` on the world's own client, once per control
period (:class:`ClearanceWatch` samples after every ``step``). The pairs:

* every robot link that moves (not the base, nor links fixed to it) and **the
  table**;
* every robot link and **every object**, except that the finger links of the
  arm that grasps an object (``grasped``: object name -> arm) are not counted
  against that object (touching it is their job while approaching, grasping
  and holding it);
* the links of **two robot models** (the other arm of a two-armed robot).

Only pairs closer than ``bound`` are reported by the engine (its broad phase
skips the rest), so a sample costs a few calls: one per model and table, per
model and object, per pair of models. What is not measured: two arms of one
model (none of the shipped robots), a held object against the world (placing
it on the table is the task), and motion between samples (at 30 Hz a hand
moving 5 cm/s near an object travels 1.7 mm between samples).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import pybullet

if TYPE_CHECKING:
    from forethought.simulator.physics import PhysicsWorld

#: Default distance (m) beyond which a pair is not measured (reported as "at least this").
BOUND = 0.05


@dataclass(frozen=True)
class Clearance:
    """The least distance (m) of one pair over an episode, and when (s, simulated)."""

    pair: str
    distance: float
    time: float

    def message(self) -> str:
        return f"{self.distance * 1000:.1f} mm: {self.pair} at t = {self.time:.2f} s"


def _moving_links(client: Any, body: int) -> set[int]:
    """Links of ``body`` with at least one non-fixed joint between them and the base."""
    n = client.getNumJoints(body)
    parent = {j: int(client.getJointInfo(body, j)[16]) for j in range(n)}
    moves = {j: client.getJointInfo(body, j)[2] != pybullet.JOINT_FIXED for j in range(n)}
    out = set()
    for link in range(n):
        j = link
        while j >= 0:
            if moves[j]:
                out.add(link)
                break
            j = parent[j]
    return out


class ClearanceMonitor:
    """Least distances of the robot to the table, objects and the other arm (module docstring).

    Parameters
    ----------
    world : PhysicsWorld
        The world to measure (its client, table, objects and link labels).
    grasped : mapping of str to str
        Object name -> the arm that grasps it (its fingers may touch it).
    bound : float
        Distance (m) beyond which pairs are not measured.
    """

    def __init__(self, world: PhysicsWorld, grasped: Mapping[str, str] | None = None,
                 bound: float = BOUND) -> None:
        if not (math.isfinite(bound) and bound > 0.0):
            raise ValueError(f"bound: expected a distance > 0 m, got {bound!r}")
        self.world = world
        self.bound = bound
        self.client = world.client
        labels = world._link_labels
        self.robots = sorted({b for b, _ in labels})
        self.moving = {b: _moving_links(self.client, b) for b in self.robots}
        objects = {name: world._object(name).body for name in world.object_names()}
        unknown = set(grasped or {}) - set(objects)
        if unknown:
            raise KeyError(f"grasped: unknown object(s) {sorted(unknown)}; the world has "
                           f"{sorted(objects)}")
        self.objects = objects
        # (robot body, object body) -> links not counted (the grasping hand's fingers).
        self.exempt: dict[tuple[int, int], set[int]] = {}
        for name, arm in (grasped or {}).items():
            fingers = {(b, link) for (b, link), lab in labels.items() if lab == f"{arm}.finger"}
            if not fingers:
                raise KeyError(f"grasped: '{name}' by arm '{arm}', which has no finger links")
            for b, link in fingers:
                self.exempt.setdefault((b, objects[name]), set()).add(link)
        self.least: dict[str, Clearance] = {}
        self.samples = 0

    def _name(self, body: int, link: int) -> str:
        label = self.world._link_labels.get((body, link), "robot")
        owner = label.rsplit(".", 1)[0]
        return f"arm '{owner}' link {self.world._link_name(body, link)}"

    def _note(self, pair: str, distance: float, time: float) -> None:
        old = self.least.get(pair)
        if old is None or distance < old.distance:
            self.least[pair] = Clearance(pair, distance, time)

    def measure(self) -> None:
        """One sample: update the least distance of every pair within ``bound``."""
        c, t = self.client, self.world.time
        self.samples += 1
        for b in self.robots:
            for p in c.getClosestPoints(bodyA=b, bodyB=self.world.table, distance=self.bound):
                if p[3] in self.moving[b]:
                    self._note(f"{self._name(b, p[3])} - the table", float(p[8]), t)
            for name, o in self.objects.items():
                skip = self.exempt.get((b, o), set())
                for p in c.getClosestPoints(bodyA=b, bodyB=o, distance=self.bound):
                    if p[3] not in skip:
                        self._note(f"{self._name(b, p[3])} - object '{name}'", float(p[8]), t)
        for i, a in enumerate(self.robots):
            for b in self.robots[i + 1:]:
                for p in c.getClosestPoints(bodyA=a, bodyB=b, distance=self.bound):
                    self._note(f"{self._name(a, p[3])} - {self._name(b, p[4])}", float(p[8]), t)

    def minimum(self) -> Clearance:
        """The closest pair so far; ``bound`` and pair "nothing within ..." when none came near."""
        if not self.least:
            return Clearance(f"nothing within {self.bound * 1000:.0f} mm", self.bound, 0.0)
        return min(self.least.values(), key=lambda c: c.distance)


class ClearanceWatch:
    """A robot interface around a :class:`PhysicsWorld` that samples clearance after each step.

    Everything but ``step`` goes to the world unchanged; ``step`` advances it
    and then calls :meth:`ClearanceMonitor.measure`.
    """

    def __init__(self, world: PhysicsWorld, monitor: ClearanceMonitor) -> None:
        self.world = world
        self.monitor = monitor

    def step(self, command: Any, n: int = 1) -> Any:
        state = self.world.step(command, n)
        self.monitor.measure()
        return state

    def __getattr__(self, name: str) -> Any:
        return getattr(self.world, name)
