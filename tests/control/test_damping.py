import numpy as np

from pakt_env.control.damping import apply_damping, damping_matrix, modal_basis
from tests.conftest import random_configuration

K = np.array([3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0])


def test_double_diagonalization_damps_every_mode(model, rng):
    zeta = np.array([0.7, 0.5, 0.9, 0.7, 0.3, 1.0])
    for _ in range(10):
        Lam = model.update(random_configuration(model, rng), np.zeros(7)).Lam
        Phi, w = modal_basis(Lam, K)
        np.testing.assert_allclose(Phi.T @ Lam @ Phi, np.eye(6), atol=1e-9)
        np.testing.assert_allclose(Phi.T @ np.diag(K) @ Phi, np.diag(w**2), atol=1e-6 * w.max() ** 2)
        D = damping_matrix(Lam, K, zeta, np.eye(6))
        np.testing.assert_allclose(D, D.T, atol=1e-9)
        np.testing.assert_allclose(Phi.T @ D @ Phi, np.diag(2 * zeta * w), atol=1e-8 * w.max())
        x = rng.normal(size=6)
        np.testing.assert_allclose(apply_damping(Lam, K, zeta, np.eye(6), x), D @ x, rtol=1e-10, atol=1e-10)


def test_unit_mass_reduces_to_2_zeta_sqrt_k():
    D = damping_matrix(np.eye(6), K, np.full(6, 0.7), np.eye(6))
    np.testing.assert_allclose(D, np.diag(2 * 0.7 * np.sqrt(K)), atol=1e-9)


def test_heavier_axes_get_more_damping():
    Lam = np.diag([4.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    D = damping_matrix(Lam, K, np.full(6, 0.7), np.eye(6))
    np.testing.assert_allclose(np.diag(D), 2 * 0.7 * np.sqrt(K * np.diag(Lam)), rtol=1e-9)
