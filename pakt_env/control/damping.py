"""Cartesian damping design by double diagonalization (Albu-Schaeffer et al., 2003).

Solve ``K phi = w^2 Lam phi`` with ``Phi^T Lam Phi = I`` and ``Phi^T K Phi = diag(w^2)``, then
``D = Q diag(2 zeta_i w_i) Q^T`` with ``Q = Lam Phi``, so that ``Phi^T D Phi = diag(2 zeta_i w_i)``:
every Cartesian mode of the arm is damped with factor ``zeta_i``, whatever the inertia.
Via the Cholesky factor ``Lam = L L^T``: ``L^-1 K L^-T = Y diag(w^2) Y^T``, ``Phi = L^-T Y``,
``Q = Lam Phi = L Y``. Damping factors are assigned to modes in ascending modal frequency.
The symmetric eigenproblem is solved by Jacobi rotations warm-started from the previous
tick's eigenvectors ``Y`` (one sweep per tick in steady operation).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.control.linalg import cholesky, inverse_lower, jacobi_eigh, mm, mv


@njit(cache=True)
def _modes(Lam, K, Y):
    """``(L, w)`` for ``Lam = L L^T``; ``Y`` (warm start, updated in place) becomes the
    eigenvectors of ``L^-1 K L^-T``, ``w`` (6,) the modal frequencies [rad/s]."""
    L = cholesky(Lam)
    L_inv = inverse_lower(L)
    A = mm(L_inv * K, L_inv.T)
    w2 = jacobi_eigh(A, Y)
    return L, np.sqrt(np.maximum(w2, 0.0))


@njit(cache=True)
def modal_basis(Lam, K):
    """``(Phi, w)``: generalized eigenvectors ``Phi`` (6, 6) and modal frequencies ``w`` (6,)
    [rad/s] of ``K phi = w^2 Lam phi``, ``K`` the diagonal stiffness (6,), sorted by ``w``."""
    Y = np.eye(6)
    L, w = _modes(Lam, K, Y)
    order = np.argsort(w)
    return inverse_lower(L).T @ Y[:, order], w[order]


@njit(cache=True)
def damping_matrix(Lam, K, zeta, Y):
    """Damping ``D`` (6, 6) [N s/m | Nm s/rad] for inertia ``Lam`` (6, 6), diagonal stiffness
    ``K`` (6,) and damping factors ``zeta`` (6,); ``Y`` (6, 6) is the warm-start modal basis,
    carried from tick to tick (start with the identity)."""
    L, w = _modes(Lam, K, Y)
    order = np.argsort(w)
    gains = np.empty(6)
    for i in range(6):
        gains[order[i]] = 2.0 * zeta[i] * w[order[i]]
    Q = L @ Y
    return (Q * gains) @ Q.T


@njit(cache=True)
def apply_damping(Lam, K, zeta, Y, x):
    """``D x`` for the damping of :func:`damping_matrix` without forming ``D``: with
    ``Q = L Y``, ``D x = L Y diag(2 zeta w) Y^T L^T x`` (matrix-vector products only)."""
    L, w = _modes(Lam, K, Y)
    order = np.argsort(w)
    y = mv(Y.T, mv(L.T, x))
    for i in range(6):
        y[order[i]] *= 2.0 * zeta[i] * w[order[i]]
    return mv(L, mv(Y, y))
