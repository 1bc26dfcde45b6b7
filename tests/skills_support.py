"""Shared helpers of the skills room's tests: the Panda embodiment, the pick-and-place scene."""

from __future__ import annotations

import numpy as np

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    EmbodimentSpec,
    MarkerSpec,
    ObjectSpec,
    Pose,
    SceneSpec,
)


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
