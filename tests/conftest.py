"""Shared fixtures: the shipped embodiments and tasks, loaded once per session."""

from __future__ import annotations

import pytest

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import EmbodimentSpec


@pytest.fixture(scope="session")
def panda() -> EmbodimentSpec:
    return load_embodiment("panda")
