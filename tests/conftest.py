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


@pytest.fixture(scope="session")
def jump_result_dir(tmp_path_factory, leg):
    """A short simulated jump written as a result directory (read-only: copy before writing)."""
    from jumpctl.control import JumpControllerParams
    from jumpctl.io.results import write_result
    from jumpctl.sim.robot import SimulationConfig, simulate

    r = simulate(SimulationConfig(controller=JumpControllerParams(push_duration_s=0.12)), leg)
    d = tmp_path_factory.mktemp("jump")
    write_result(d, r.summary, r.arrays)
    return d
