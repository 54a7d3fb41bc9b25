"""EMG activation robust to the burst's shape (issue 15 item 4).

Bursts of jumpctl.study.synthetic.emg_record (independent of the analysis): a sharp onset, a
40 ms and a 100 ms linear rise, each over 12 noise seeds; the truth is where the excitation
reaches 95 % of its plateau. Measured (``pytest -s``, these 12 seeds): the fitted rise's
absolute error has medians 1.6 / 13.9 / 16.5 ms, 75th percentiles 7.1 / 16.5 / 26.8 ms and
maxima 56 / 62 / 64 ms for sharp / 40 ms / 100 ms; the literal last-crossing-of-95 %-of-the-
maximum rule has medians 82 / 82 / 65 ms. Stated bound: median |error| <= 20 ms and 75th
percentile <= 30 ms for every shape (single trials can be off by up to ~65 ms: the EMG
amplitude itself is random).
"""

from __future__ import annotations

import numpy as np
import pytest

from jumpctl.study.emg import analyze_emg
from jumpctl.study.synthetic import EMG_SHAPES_S, emg_record

T_ACT, T_OFF = 1.69, 1.84
SEEDS = range(12)
MEDIAN_BOUND_S = 0.020
P75_BOUND_S = 0.030


def _errors(tmp_path, rise_s):
    t = np.round(np.arange(0.0, 3.5, 1e-3), 9)
    fit, literal = [], []
    for seed in SEEDS:
        x = emg_record(t, T_ACT, T_OFF, rise_s, np.random.default_rng(seed))
        p = tmp_path / f"emg{seed}.csv"
        np.savetxt(p, np.column_stack([t, x]), delimiter=",", header="time_s,emg_V", comments="")
        em = analyze_emg(p, until_s=T_OFF)
        fit.append(em.activation_time_s - T_ACT)
        literal.append(em.quality["activation_time_95pct_of_maximum_s"] - T_ACT)
    return np.abs(fit), np.abs(literal)


@pytest.mark.parametrize("shape", list(EMG_SHAPES_S))
def test_activation_error_per_burst_shape_is_bounded(tmp_path, shape):
    fit, literal = _errors(tmp_path, EMG_SHAPES_S[shape])
    print(
        f"{shape}: fitted median {np.median(fit) * 1e3:.1f} ms, p75 "
        f"{np.percentile(fit, 75) * 1e3:.1f} ms, max {fit.max() * 1e3:.1f} ms; literal median "
        f"{np.median(literal) * 1e3:.1f} ms"
    )
    assert np.median(fit) <= MEDIAN_BOUND_S
    assert np.percentile(fit, 75) <= P75_BOUND_S
    assert np.median(literal) > np.median(fit)  # the literal rule is the worse one


def test_a_record_without_a_burst_is_refused(tmp_path):
    from jumpctl.study.recordings import DataError

    t = np.round(np.arange(0.0, 3.0, 1e-3), 9)
    x = 2e-5 * np.random.default_rng(0).normal(size=t.size)
    p = tmp_path / "emg.csv"
    np.savetxt(p, np.column_stack([t, x]), delimiter=",", header="time_s,emg_V", comments="")
    with pytest.raises(DataError, match="no burst"):
        analyze_emg(p, until_s=2.0)
