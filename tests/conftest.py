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


@pytest.fixture(scope="session")
def lab_session(tmp_path_factory):
    """Recordings of one virtual subject and its truth record (read-only)."""
    from jumpctl.model.human import HumanLink, HumanSubject
    from jumpctl.study.lab import render_session

    d = tmp_path_factory.mktemp("session")
    truth = render_session(d, HumanSubject(1.80, 75.0), HumanLink(k_at_N_per_m=8e5), seed=3)
    return d, truth


@pytest.fixture(scope="session")
def human_result_dir(tmp_path_factory):
    """A simulated human jump written by the CLI (read-only: copy before writing)."""
    from jumpctl.cli.app import main

    d = tmp_path_factory.mktemp("human")
    assert main(["simulate-human", "--k-at", "8e5", "--out", str(d)]) == 0
    return d


@pytest.fixture(scope="session")
def default_solve_dir(tmp_path_factory):
    """``jumpctl solve`` with its defaults, run once for the session (read-only)."""
    from jumpctl.cli.app import main

    d = tmp_path_factory.mktemp("solve") / "solve"
    assert main(["solve", "--out", str(d)]) == 0
    return d
