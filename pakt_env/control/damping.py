"""Cartesian damping design by double diagonalization (Albu-Schaeffer et al., 2003).

Solve ``K phi = w^2 Lam phi`` with ``Phi^T Lam Phi = I`` and ``Phi^T K Phi = diag(w^2)``, then
``D = Q diag(2 zeta_i w_i) Q^T`` with ``Q = Lam Phi``, so that ``Phi^T D Phi = diag(2 zeta_i w_i)``:
every Cartesian mode of the arm is damped with factor ``zeta_i``, whatever the inertia.
Via the Cholesky factor ``Lam = L L^T``: ``L^-1 K L^-T = Y diag(w^2) Y^T``, ``Phi = L^-T Y``,
``Q = Lam Phi = L Y``. Damping factors are assigned to modes in ascending modal frequency.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def modal_basis(Lam, K):
    """``(Phi, w)``: generalized eigenvectors ``Phi`` (6, 6) and modal frequencies ``w`` (6,)
    [rad/s] of ``K phi = w^2 Lam phi``; ``K`` diagonal stiffness (6,)."""
    L = np.linalg.cholesky(Lam)
    L_inv = np.linalg.inv(L)
    A = (L_inv * K) @ L_inv.T
    w2, Y = np.linalg.eigh(0.5 * (A + A.T))
    return L_inv.T @ Y, np.sqrt(np.maximum(w2, 0.0))


@njit(cache=True)
def damping_matrix(Lam, K, zeta):
    """Damping ``D`` (6, 6) [N s/m | Nm s/rad] for inertia ``Lam`` (6, 6), diagonal stiffness
    ``K`` (6,) and damping factors ``zeta`` (6,)."""
    Phi, w = modal_basis(Lam, K)
    Q = Lam @ Phi
    return (Q * (2.0 * zeta * w)) @ Q.T
