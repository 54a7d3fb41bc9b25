import numpy as np
import pytest

from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.leg import LegModel


@pytest.fixture(scope="session")
def leg() -> LegModel:
    return LegModel(armature_kg_m2=ActuatorSet().armature())


@pytest.fixture(scope="session")
def bare_leg() -> LegModel:
    """Leg without rotor inertia (for comparisons with plain rigid-body references)."""
    return LegModel()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
