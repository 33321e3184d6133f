import numpy as np

from pakt_env.control.damping import damping_matrix
from pakt_env.control.linalg import cholesky, jacobi_eigh, spd_inverse_into
from tests.conftest import random_configuration


def _spd(rng, n):
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


def test_cholesky_and_inverse_match_numpy(rng):
    for n in (6, 7):
        A = _spd(rng, n)
        np.testing.assert_allclose(cholesky(A), np.linalg.cholesky(A), atol=1e-12)
        A_inv = np.empty_like(A)
        spd_inverse_into(A, A_inv)
        np.testing.assert_allclose(A_inv @ A, np.eye(n), atol=1e-10)
        np.testing.assert_array_equal(A_inv, A_inv.T)


def test_jacobi_eigh_matches_numpy_from_any_start(rng):
    A = _spd(rng, 6)
    for V0 in (np.eye(6), np.linalg.qr(rng.normal(size=(6, 6)))[0]):
        V = V0.copy()
        w = jacobi_eigh(A, V)
        np.testing.assert_allclose(V.T @ V, np.eye(6), atol=1e-12)
        np.testing.assert_allclose(A @ V, V * w, atol=1e-10)
        np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(A), rtol=1e-12)


def test_warm_started_damping_equals_cold_start_along_a_motion(model, rng):
    K = np.array([3000.0] * 3 + [300.0] * 3)
    zeta = np.full(6, 0.7)
    q = random_configuration(model, rng)
    dq = rng.normal(0, 0.5, 7)
    Y = np.eye(6)
    for _ in range(200):
        q = q + 1e-3 * dq
        Lam = model.update(q, dq).Lam
        np.testing.assert_allclose(damping_matrix(Lam, K, zeta, Y), damping_matrix(Lam, K, zeta, np.eye(6)),
                                   rtol=1e-9, atol=1e-9)
