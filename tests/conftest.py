"""Shared fixtures: the compiled scene and its home-pose data (read-only use)."""

from __future__ import annotations

import mujoco
import pytest

from pushsim.sim.model import home_data, load_model


@pytest.fixture(scope="session")
def model() -> mujoco.MjModel:
    return load_model()


@pytest.fixture()
def home(model: mujoco.MjModel) -> mujoco.MjData:
    return home_data(model)
