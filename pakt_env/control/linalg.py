"""Small dense linear algebra for the 1 kHz loop (numba, loops, no BLAS/LAPACK call overhead).

For 6x6 and 7x7 matrices a LAPACK call from numba costs about a microsecond of overhead and a
BLAS product (numba's ``@``) about 0.18 us; these loop versions cost a fraction of that and
allocate only their outputs (``*_into``: none). Transposes are views: ``mv(A.T, x)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def matmul_into(A, B, out):
    """``out = A B``."""
    for a in range(A.shape[0]):
        for b in range(B.shape[1]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[a, k] * B[k, b]
            out[a, b] = s


@njit(cache=True, inline="always")
def matvec_into(A, x, out):
    """``out = A x``."""
    for a in range(A.shape[0]):
        s = 0.0
        for k in range(A.shape[1]):
            s += A[a, k] * x[k]
        out[a] = s


@njit(cache=True)
def mm(A, B):
    """``A B`` (new array)."""
    out = np.empty((A.shape[0], B.shape[1]))
    matmul_into(A, B, out)
    return out


@njit(cache=True)
def mv(A, x):
    """``A x`` (new array)."""
    out = np.empty(A.shape[0])
    matvec_into(A, x, out)
    return out


@njit(cache=True)
def cholesky(A):
    """Lower-triangular ``L`` with ``A = L L^T`` for a symmetric positive-definite ``A``."""
    n = A.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            raise np.linalg.LinAlgError("matrix is not positive definite")
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return L


@njit(cache=True)
def inverse_lower(L):
    """Inverse of a lower-triangular matrix (forward substitution)."""
    n = L.shape[0]
    X = np.zeros((n, n))
    for j in range(n):
        X[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * X[k, j]
            X[i, j] = s / L[i, i]
    return X


@njit(cache=True)
def spd_inverse_into(A, out):
    """``out = A^-1`` for a symmetric positive-definite ``A``, via Cholesky ``A = L L^T`` and
    ``A^-1 = L^-T L^-1``; exactly symmetric."""
    n = A.shape[0]
    X = inverse_lower(cholesky(A))
    for i in range(n):
        for j in range(i + 1):
            s = 0.0
            for k in range(i, n):  # X lower-triangular: X[k, i] = 0 for k < i
                s += X[k, i] * X[k, j]
            out[i, j] = out[j, i] = s


@njit(cache=True)
def jacobi_eigh(A, V, tol=1e-14, max_sweeps=12):
    """Eigen-decomposition of a symmetric ``A`` by cyclic Jacobi rotations, warm-started from
    the orthogonal ``V`` (updated in place to the eigenvectors, as columns). Returns the
    eigenvalues (unsorted, in the order of ``V``'s columns). A good warm start (last tick's
    basis) converges in one sweep."""
    n = A.shape[0]
    B = mm(V.T, mm(A, V))
    for _ in range(max_sweeps):
        off = 0.0
        diag = 0.0
        for p in range(n):
            diag += B[p, p] * B[p, p]
            for q in range(p + 1, n):
                off += B[p, q] * B[p, q]
        if off <= tol * tol * diag:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                bpq = B[p, q]
                if abs(bpq) < 1e-300:
                    continue
                theta = (B[q, q] - B[p, p]) / (2.0 * bpq)
                t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    bkp, bkq = B[k, p], B[k, q]
                    B[k, p] = c * bkp - s * bkq
                    B[k, q] = s * bkp + c * bkq
                for k in range(n):
                    bpk, bqk = B[p, k], B[q, k]
                    B[p, k] = c * bpk - s * bqk
                    B[q, k] = s * bpk + c * bqk
                for k in range(n):
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
    return np.diag(B).copy()
