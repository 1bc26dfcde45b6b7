"""The shipped skills. Importing this package registers each of them (``@register``).

Names, parameters, outcomes, needs and promises follow the skills contract
(reach, haptic_grasp, lift, place, release, retreat); see each module.
"""

from forethought.skills.library import grasp, lift, place, reach, release, retreat

__all__ = ["grasp", "lift", "place", "reach", "release", "retreat"]
