"""Shared helpers of the skills room's tests: the Panda embodiment, the pick-and-place scene,
a world whose beliefs are the physics world's object poses."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    EmbodimentSpec,
    MarkerSpec,
    ObjectBelief,
    ObjectSpec,
    Pose,
    SceneSpec,
)
from forethought.architecture.interfaces.mock_world import SceneWorld


def panda() -> EmbodimentSpec:
    """The shipped Panda embodiment (architecture/embodiments/panda.toml)."""
    return load_embodiment("panda")


def pick_place_scene() -> SceneSpec:
    """A 5 cm, 0.1 kg cube at (0.1, 0, 0.025) and a goal marker at (0.1, 0.25, 0)."""
    cube = ObjectSpec(name="cube", shape="box", size=(0.05, 0.05, 0.05), mass=0.1,
                      friction=1.0, pose=Pose((0.1, 0.0, 0.025)))
    goal = MarkerSpec(name="goal", pose=Pose((0.1, 0.25, 0.0)))
    return SceneSpec(objects=(cube,), markers=(goal,))


def random_q(emb: EmbodimentSpec, rng: np.random.Generator, arm: str = "arm") -> np.ndarray:
    """Uniform joint angles (rad) inside the arm's limits."""
    a = emb.arm(arm)
    return rng.uniform(np.asarray(a.lower), np.asarray(a.upper))


class TruthWorld(SceneWorld):
    """Beliefs = the physics world's current object poses (``world``: a PhysicsWorld)."""

    def __init__(self, scene: SceneSpec, world: Any) -> None:
        super().__init__(scene, position_std=0.001)
        self.world = world

    def object(self, name: str) -> ObjectBelief:
        b = super().object(name)
        return dataclasses.replace(b, pose=self.world.object_pose(name))
