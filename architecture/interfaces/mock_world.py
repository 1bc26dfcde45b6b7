"""A world belief that is just a scene: the test seam of the world interface.

:class:`SceneWorld` answers a skill's questions about the world from a
:class:`~architecture.interfaces.SceneSpec` as declared, without physics; it is
the counterpart of :class:`~architecture.interfaces.mock_robot.MockRobot`.
Like the interface, it imports nothing of ours but the interfaces.
"""

from __future__ import annotations

from forethought.architecture.interfaces import MarkerSpec, ObjectBelief, SceneSpec
from forethought.architecture.interfaces.errors import did_you_mean


class SceneWorld:
    """A :class:`~architecture.interfaces.WorldInterface` that believes exactly a scene.

    Objects keep their declared poses (``position_std`` m is reported as
    given); the table top is at z = 0. Unknown names raise KeyError listing
    the known ones.
    """

    def __init__(self, scene: SceneSpec, position_std: float = 0.005) -> None:
        self.scene = scene
        self.position_std = float(position_std)

    def object_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.scene.objects)

    def object(self, name: str) -> ObjectBelief:
        try:
            o = self.scene.object(name)
        except KeyError:
            names = self.object_names()
            raise KeyError(f"object '{name}' is not in the scene{did_you_mean(name, names)}; "
                           f"objects: {', '.join(names)}") from None
        return ObjectBelief(name=o.name, shape=o.shape, size=o.size, pose=o.pose,
                            position_std=self.position_std, mass=o.mass, friction=o.friction)

    def marker(self, name: str) -> MarkerSpec:
        try:
            return self.scene.marker(name)
        except KeyError:
            names = [m.name for m in self.scene.markers]
            raise KeyError(f"marker '{name}' is not in the scene{did_you_mean(name, names)}; "
                           f"markers: {', '.join(names)}") from None

    def table_height(self) -> float:
        return 0.0
