"""Metrics over logged arrays (jumpctl.sim.summary), against hand computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jumpctl.control.base import Mode
from jumpctl.model.leg import Contact
from jumpctl.sim.summary import (
    ballistic_flight,
    joint_power_W,
    max_abs_torque_Nm,
    max_cop_outside_support_m,
    max_friction_ratio,
    max_push_off_deviation,
    negative_work_J,
    net_work_J,
    positive_work_J,
    stance_mask,
    time_steps_s,
)

T = np.array([0.0, 0.1, 0.3, 0.4])
TAU = np.array([[1.0, -2.0, 0.0], [2.0, 1.0, 0.0], [-1.0, 1.0, 5.0], [4.0, 0.0, 0.0]])
OMEGA = np.array([[1.0, 1.0, 0.0], [1.0, -1.0, 0.0], [2.0, 2.0, 1.0], [1.0, 1.0, 1.0]])


def test_work_is_the_left_point_sum_with_a_zero_last_step():
    assert list(time_steps_s(T)) == pytest.approx([0.1, 0.2, 0.1, 0.0])
    p = joint_power_W(TAU, OMEGA)  # ankle 1, 2, -2, 4; knee -2, -1, 2, 0; hip 0, 0, 5, 0
    pos, neg, net = positive_work_J(p, T), negative_work_J(p, T), net_work_J(p, T)
    # ankle: 1·0.1 + 2·0.2 (the last row's 4 W counts 0 s); −2·0.1
    assert pos["ankle"] == pytest.approx(0.5) and neg["ankle"] == pytest.approx(-0.2)
    assert pos["knee"] == pytest.approx(0.2) and neg["knee"] == pytest.approx(-0.4)
    assert pos["hip"] == pytest.approx(0.5) and neg["hip"] == 0.0
    for n in ("ankle", "knee", "hip"):
        assert net[n] == pytest.approx(pos[n] + neg[n])


def test_peak_torque_over_all_or_some_rows():
    assert max_abs_torque_Nm(TAU) == {"ankle": 4.0, "knee": 2.0, "hip": 5.0}
    rows = np.array([True, True, False, False])
    assert max_abs_torque_Nm(TAU, rows) == {"ankle": 2.0, "knee": 2.0, "hip": 0.0}
    assert max_abs_torque_Nm(TAU, np.zeros(4, bool)) == {"ankle": 0.0, "knee": 0.0, "hip": 0.0}


def test_ballistic_flight_closed_form():
    rise, apex = ballistic_flight(0.8, 2.0, 9.81)
    assert rise == pytest.approx(4.0 / (2 * 9.81)) and apex == pytest.approx(0.8 + rise)
    assert ballistic_flight(0.8, -1.0, 9.81) == (0.0, 0.8)


PHASE = np.array([Contact.FLAT_FOOT, Contact.FLAT_FOOT, Contact.TOE_PIVOT, Contact.FLIGHT, 3])
GRF = np.array([[10.0, 100.0], [-30.0, 100.0], [40.0, 100.0], [0.0, 0.0], [90.0, 1.0]])


def test_friction_ratio_only_on_loaded_stance_rows():
    assert stance_mask(PHASE).tolist() == [True, True, True, False, False]
    assert max_friction_ratio(PHASE, GRF, weight_N=100.0) == pytest.approx(0.4)
    # a row under 5 % of the weight does not count
    light = GRF.copy()
    light[2, 1] = 4.0
    assert max_friction_ratio(PHASE, light, weight_N=100.0) == pytest.approx(0.3)
    assert max_friction_ratio(PHASE[3:], GRF[3:], weight_N=100.0) == 0.0


def test_cop_outside_the_flat_foot_on_either_side():
    toe_x = np.full(5, 0.5)
    heel_x = -0.2  # support [0.3, 0.5]
    inside = np.array([0.45, 0.31, 0.0, np.nan, np.nan])  # the toe-pivot row does not count
    assert max_cop_outside_support_m(PHASE, GRF, inside, toe_x, heel_x, 100.0) == 0.0
    ahead = np.array([0.53, 0.4, 0.0, np.nan, np.nan])
    assert max_cop_outside_support_m(PHASE, GRF, ahead, toe_x, heel_x, 100.0) == pytest.approx(0.03)
    behind = np.array([0.4, 0.25, 0.0, np.nan, np.nan])
    assert max_cop_outside_support_m(PHASE, GRF, behind, toe_x, heel_x, 100.0) == pytest.approx(
        0.05
    )


def test_push_off_deviation_ignores_other_rows_and_nan():
    log = {
        "mode": [Mode.PUSH, Mode.PUSH, Mode.BRAKE, Mode.PUSH],
        "phase": [Contact.FLAT_FOOT, Contact.TOE_PIVOT, Contact.TOE_PIVOT, Contact.FLIGHT],
        "tau_cmd": [[1.0, 0, 0], [0, 3.0, 0], [0, 0, 9.0], [0, 0, 9.0]],
        "tau": [[1.0, 0, 0], [0, 2.5, 0], [0, 0, 0.0], [0, 0, 0.0]],
        "com_position": [[0, 0.5], [0, 0.6], [0, 0.7], [0, 0.8]],
        "com_height_ref_m": [math.nan, 0.62, 0.0, 0.0],
    }
    excess, tracking = max_push_off_deviation(log)
    assert excess == pytest.approx(0.5) and tracking == pytest.approx(0.02)
