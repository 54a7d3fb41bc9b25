"""The Schur elimination's fast paths, bit for bit against the plain computation they replace."""

from __future__ import annotations

import numpy as np
import pytest

from jumpctl.control.schur import passive_acceleration_map, passive_split, schur_complement


def _plain(H, C, g, passive):
    """Eqs. (22) and (24) with fancy indexing and LAPACK throughout (the former code)."""
    n = H.shape[0]
    p = np.array(sorted(set(passive)), dtype=int)
    a = np.array([i for i in range(n) if i not in set(passive)], dtype=int)
    N = np.zeros((n, a.size))
    N[a, np.arange(a.size)] = 1.0
    drift = np.zeros(n)
    if not p.size:
        return N, drift, H.copy(), C.copy()
    X = np.linalg.solve(H[np.ix_(p, p)], np.column_stack([H[np.ix_(p, a)], C[p]]))
    N[p], drift[p] = -X[:, : a.size], -X[:, a.size]
    Y = np.linalg.solve(H[np.ix_(p, p)], np.column_stack([H[np.ix_(p, a)], C[p], g[p]]))
    H21 = H[np.ix_(a, p)]
    H_new = H[np.ix_(a, a)] - H21 @ Y[:, : a.size]
    return N, drift, 0.5 * (H_new + H_new.T), C[a] - H21 @ Y[:, a.size]


@pytest.mark.parametrize("passive", [[], [0], [0, 1], [0, 1, 2], [1], [0, 2], [2, 0]])
def test_elimination_is_bit_for_bit_the_plain_one(rng, passive):
    n = 6
    for _ in range(50):
        A = rng.normal(size=(n, n))
        H = A @ A.T + n * np.eye(n)
        C, g = rng.normal(size=n), np.zeros(n)
        N, drift = passive_acceleration_map(H, C, passive)
        H_new, C_new, _ = schur_complement(H, C, g, passive)
        for got, ref in zip((N, drift, H_new, C_new), _plain(H, C, g, passive), strict=True):
            assert np.array_equal(got, ref)


def test_eliminated_rows_carry_no_force(rng):
    n, passive = 5, [0, 1]
    A = rng.normal(size=(n, n))
    H, bias = A @ A.T + n * np.eye(n), rng.normal(size=n)
    p, a = passive_split(n, passive)
    N, drift = passive_acceleration_map(H, bias, passive)
    H_new, b_new, _ = schur_complement(H, bias, np.zeros(n), passive)
    qdd2 = rng.normal(size=a.size)
    tau = H @ (N @ qdd2 + drift) + bias  # H q̈ + bias = [0; τ₂] for every q̈₂
    np.testing.assert_allclose(tau[p], 0.0, atol=1e-10)
    np.testing.assert_allclose(tau[a], H_new @ qdd2 + b_new, rtol=1e-10, atol=1e-10)


def test_split_is_cached_and_read_only():
    p, a = passive_split(4, [2, 0, 0])
    assert p.tolist() == [0, 2] and a.tolist() == [1, 3]
    assert passive_split(4, (0, 2))[0] is p
    with pytest.raises(ValueError):
        p[0] = 1
