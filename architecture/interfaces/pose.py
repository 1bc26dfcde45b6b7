"""Poses: a position and an (x, y, z, w) quaternion in the world frame (SI units)."""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

IDENTITY_QUAT: Quat = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Pose:
    """A rigid pose: ``position`` in m, ``orientation`` as an (x, y, z, w) quaternion."""

    position: Vec3
    orientation: Quat = IDENTITY_QUAT

    def as_dict(self) -> dict[str, list[float]]:
        return {"position": list(self.position), "orientation": list(self.orientation)}

