"""The controllers' closed-form small solves against NumPy's general ones."""

from __future__ import annotations

import numpy as np
import pytest

from jumpctl.control.schur import eliminate_passive, passive_acceleration_map, schur_complement
from jumpctl.control.squat_jump import damped_least_squares


def _svd_dls(J, rhs, rcond):
    U, S, Vt = np.linalg.svd(J)
    lam2 = (rcond * S[0]) ** 2
    return Vt.T @ ((S / (S**2 + lam2)) * (U.T @ rhs))


@pytest.mark.parametrize("n", [1, 2, 3])
def test_damped_least_squares_equals_the_svd_form(rng, n):
    for _ in range(50):
        J = rng.normal(size=(n, n))
        rhs = rng.normal(size=n)
        ref = _svd_dls(J, rhs, 1e-3)
        np.testing.assert_allclose(damped_least_squares(J, rhs, 1e-3), ref, rtol=1e-9, atol=1e-12)


def test_damped_least_squares_near_a_singular_task(rng):
    J = np.diag([1.0, 1e-5, 2.0]) @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
    rhs = rng.normal(size=3)
    np.testing.assert_allclose(damped_least_squares(J, rhs, 1e-3), _svd_dls(J, rhs, 1e-3),
                               rtol=1e-9)  # fmt: skip


@pytest.mark.parametrize("passive", [[], [0], [0, 1], [0, 1, 2], [1], [0, 2], [0, 1, 2, 3]])
def test_one_elimination_gives_eq_22_and_eq_24(rng, passive):
    n = 6
    A = rng.normal(size=(n, n))
    H = A @ A.T + n * np.eye(n)
    bias = rng.normal(size=n)
    p = np.array(sorted(passive), dtype=int)
    a = np.array([i for i in range(n) if i not in passive], dtype=int)
    N, drift, H_new, b_new = eliminate_passive(H, bias, p, a)
    N_ref, d_ref = passive_acceleration_map(H, bias, passive)
    Hn_ref, bn_ref, _ = schur_complement(H, bias, np.zeros(n), passive)
    np.testing.assert_allclose(N, N_ref, atol=1e-13)
    np.testing.assert_allclose(drift, d_ref, atol=1e-13)
    np.testing.assert_allclose(H_new, Hn_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b_new, bn_ref, rtol=1e-12, atol=1e-12)
    # every q̈₂ gives passive rows with zero generalised force: H q̈ + bias = [0; τ₂]
    qdd2 = rng.normal(size=a.size)
    tau = H @ (N @ qdd2 + drift) + bias
    np.testing.assert_allclose(tau[p], 0.0, atol=1e-10)
    np.testing.assert_allclose(tau[a], H_new @ qdd2 + b_new, rtol=1e-10, atol=1e-10)
