"""Snapshots of a :class:`~simulator.physics.PhysicsWorld`: save, restore, discard.

PyBullet's ``saveState`` keeps positions, velocities and contacts but not what
Forethought keeps beside them: the step count (simulated time), the motor
targets (PyBullet forgets them on restore, bullet3 issue 4364), scheduled
pushes, removed objects and the cached sensor reading. :class:`SnapshotsMixin`
keeps those in a :class:`SavedState` per snapshot id, so that a restored world
continues bit-identically (tests/test_physics_world.py). The noise generator is
not part of a snapshot.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from forethought.architecture.interfaces import GripperCommand, Push
from forethought.simulator.arbitrator import ArmTarget, ControlArbitrator
from forethought.simulator.bodies import ObjectBody

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient


@dataclass
class RawReading:
    """Noise-free sensor readings of one instant (cached until the world changes)."""

    arms: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
    grippers: dict[str, tuple[float, float, float, np.ndarray]]


@dataclass
class SavedState:
    """What a snapshot keeps besides PyBullet's own state."""

    steps: int
    commands: tuple[dict[str, ArmTarget], dict[str, GripperCommand]]
    pushes: list[tuple[int, Push]]
    removed: frozenset[str]
    raw: RawReading


class SnapshotsMixin:
    """``save``/``restore``/``discard``/``snapshot`` for :class:`~simulator.physics.PhysicsWorld`.

    The attributes and methods declared here are the world's; the mixin only
    reads and resets them.
    """

    client: BulletClient
    arbitrator: ControlArbitrator
    _objects: dict[str, ObjectBody]
    _removed: set[str]
    _pushes: list[tuple[int, Push]]
    _steps: int
    _saved: dict[int, SavedState]
    _raw: RawReading | None

    if TYPE_CHECKING:

        def _read_raw(self) -> RawReading: ...

        def _park(self, obj: ObjectBody) -> None: ...

        def _unpark(self, obj: ObjectBody) -> None: ...

        def _send_all(self) -> None: ...

        def _forget_velocities(self) -> None: ...

    def save(self) -> int:
        """Snapshot the world (PyBullet state + time, motor targets, pushes, removals)."""
        sid = int(self.client.saveState())
        self._saved[sid] = SavedState(
            self._steps,
            self.arbitrator.save(),
            list(self._pushes),
            frozenset(self._removed),
            self._read_raw(),
        )
        return sid

    def restore(self, state_id: int) -> None:
        """Return to a snapshot; the motors get their saved targets back (bullet3 4364)."""
        saved = self._saved.get(state_id)
        if saved is None:
            raise KeyError(f"restore: no saved state {state_id} (known: {sorted(self._saved)})")
        for name in self._removed - saved.removed:
            self._unpark(self._objects[name])
        self.client.restoreState(stateId=state_id)
        for name in saved.removed - self._removed:
            self._park(self._objects[name])
        self._removed = set(saved.removed)
        self._steps = saved.steps
        self.arbitrator.restore(saved.commands)
        self._pushes = list(saved.pushes)
        self._send_all()
        self._raw = saved.raw
        self._forget_velocities()

    def discard(self, state_id: int) -> None:
        """Free a snapshot."""
        if self._saved.pop(state_id, None) is None:
            raise KeyError(f"discard: no saved state {state_id}")
        self.client.removeState(state_id)

    @contextmanager
    def snapshot(self) -> Iterator[int]:
        """``with world.snapshot(): ...`` runs the block, then restores and discards."""
        sid = self.save()
        try:
            yield sid
        finally:
            self.restore(sid)
            self.discard(sid)
