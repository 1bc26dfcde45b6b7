"""The world model: the robot's belief, prediction, comparison, surprise and belief updates.

The predict / act / perceive cycle of one state (docs/world-model.md)::

    belief.sync_robot(robot.read_state())                                # proprioception
    prediction = belief.predict(lambda r: run_skill(skill, r), [arm])    # fork, run, restore
    result = run_skill(skill, robot)                                      # act
    observed = collect_signals(robot, result, [arm])                      # perceive
    surprises = compare(state, prediction.signals, observed, tolerances, beliefs=belief,
                        signals=skill.spec.signals)
    belief.adopt(prediction)                      # the predicted end state is the prior
    events = update_belief(belief, observed, surprises, signals=skill.spec.signals)

Importing this package does not import PyBullet: :class:`BeliefWorld` builds
its :class:`~simulator.physics.PhysicsWorld` when it is constructed.
"""

from forethought.world_model.belief import BeliefWorld, Prediction
from forethought.world_model.compare import (
    ModelFloors,
    Tolerances,
    compare,
    difference_magnitude,
    max_level,
    unknown_contacts,
)
from forethought.world_model.conditions import (
    WorldView,
    evaluate,
    object_extents,
    view_from_belief,
    view_from_signals,
)
from forethought.world_model.signals import collect_signals
from forethought.world_model.update import (
    fuse_position,
    grow_std,
    kalman_gain,
    mass_from_load,
    mass_from_wrist_force,
    update_belief,
)

__all__ = [
    "BeliefWorld",
    "ModelFloors",
    "Prediction",
    "Tolerances",
    "WorldView",
    "collect_signals",
    "compare",
    "difference_magnitude",
    "evaluate",
    "fuse_position",
    "grow_std",
    "kalman_gain",
    "mass_from_load",
    "mass_from_wrist_force",
    "max_level",
    "object_extents",
    "unknown_contacts",
    "update_belief",
    "view_from_belief",
    "view_from_signals",
]
