"""The shipped skills, and the one list of them (:data:`SHIPPED`).

Each module holds one skill class (reach, haptic_grasp, lift, place, release,
retreat, bimanual_grasp, bimanual_lift, regrasp, bimanual_transport,
bimanual_place), a plain class with its
:class:`~architecture.interfaces.SkillSpec`.
Importing them registers nothing: :mod:`skills.registry` registers the
classes of :data:`SHIPPED`. A new shipped skill is one module plus one line here.
"""

from __future__ import annotations

from forethought.skills.base import Skill
from forethought.skills.library.bimanual_grasp import BimanualGrasp
from forethought.skills.library.bimanual_lift import BimanualLift
from forethought.skills.library.bimanual_place import BimanualPlace
from forethought.skills.library.bimanual_transport import BimanualTransport
from forethought.skills.library.grasp import HapticGrasp
from forethought.skills.library.lift import Lift
from forethought.skills.library.place import Place
from forethought.skills.library.reach import Reach
from forethought.skills.library.regrasp import Regrasp
from forethought.skills.library.release import Release
from forethought.skills.library.retreat import Retreat

#: Every skill Forethought ships; skills.registry registers them in this order.
SHIPPED: tuple[type[Skill], ...] = (Reach, HapticGrasp, Lift, Place, Release, Retreat,
                                     BimanualGrasp, BimanualLift, Regrasp, BimanualTransport,
                                     BimanualPlace)

__all__ = ["SHIPPED", "BimanualGrasp", "BimanualLift", "BimanualPlace", "BimanualTransport",
           "HapticGrasp", "Lift", "Place", "Reach", "Regrasp", "Release", "Retreat"]
