"""Kinematics and dynamics of a serial chain of revolute joints in compiled code (numba).

One call per 1 kHz tick evaluates everything the controller stack needs at ``(q, dq)``: the
TCP pose, its Jacobian ``J`` and ``Jdot`` (``LOCAL_WORLD_ALIGNED``: TCP point, base axes,
twists ``[v; w]``), the joint-space inertia ``M`` (composite rigid bodies), the Coriolis matrix
``C``, the gravity torque ``g`` and the task-space terms ``M^-1``, ``J M^-1``,
``Lam = (J M^-1 J^T)^-1`` and ``J dq``.

Spatial algebra is in base coordinates at the base origin, motion ``[v; w]``, force ``[f; n]``.
Joint ``i``'s motion subspace is ``S_i = [o_i x z_i; z_i]`` (axis ``z_i`` through ``o_i``),
body velocities ``V_i = V_{i-1} + S_i dq_i``, ``Sdot_i = V_i x S_i``. With composite inertias
``Ic_k = sum_{i>=k} I_i``::

    M_kj = S_k^T Ic_m S_j,   C_kj = S_k^T (Ic_m Sdot_j + Bc_m S_j),   m = max(k, j),

``B_i = (V_i x* I_i - I_i V_i x + (I_i V_i) xbar*) / 2`` (its symmetric part is ``Idot_i / 2``,
its skew part makes ``C dq`` the Coriolis and centrifugal torque), hence ``Mdot = C + C^T``;
this is the factorization Pinocchio's ``computeCoriolisMatrix`` returns. ``g_k = S_k^T Ic_k a_g``
with ``a_g = -gravity``. The model data are read from a Pinocchio model once
(:func:`pack_chain`), so that URDF parsing, payloads and frames stay Pinocchio's; the tests
check every output against Pinocchio's algorithms to 1e-10.

All arrays of one evaluation live in one flat buffer (:func:`unpack`) so that a tick passes
four arrays into compiled code.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit

from pakt_env.control.linalg import matmul_into, matvec_into, spd_inverse_into
from pakt_env.errors import ConfigError

N_JOINTS = 7
# Per joint row of the packed chain: placement in the parent joint frame (R 9, p 3), joint
# axis (3), mass (1), centre of mass (3) and rotational inertia about it (9), joint frame.
_PR, _PP, _AX, _MASS, _COM, _INERTIA, ROW = 0, 9, 12, 15, 16, 19, 28
# The last row: TCP placement in the last joint frame (R 9, p 3) and the gravity vector (3).
_TCP_R, _TCP_P, _GRAVITY = 0, 9, 12

# The flat dynamics buffer, in this order (:func:`unpack`): p (3), R (3, 3), J, Jdot (6, 7),
# M, M_inv, C (7, 7), g (7), Lam (6, 6), JM_inv (6, 7), twist (6).
FIELDS = ("p", "R", "J", "Jdot", "M", "M_inv", "C", "g", "Lam", "JM_inv", "twist")
BUFFER_SIZE = 334


def pack_chain(model: pin.Model, tcp_frame_id: int) -> np.ndarray:
    """The chain of a Pinocchio model with 7 revolute joints in series as one (8, 28) array
    (7 joint rows, then the TCP frame and gravity). Raises for any other kinematic structure."""
    if model.njoints != N_JOINTS + 1 or list(model.parents)[1:] != list(range(N_JOINTS)):
        raise ConfigError(f"expected a serial chain of {N_JOINTS} joints, got parents {list(model.parents)}")
    packed = np.zeros((N_JOINTS + 1, ROW))
    unit = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
    for i in range(1, N_JOINTS + 1):
        joint = model.joints[i]
        kind = joint.shortname()
        if kind in unit:
            axis = np.array(unit[kind])
        elif kind == "JointModelRevoluteUnaligned":
            axis = np.asarray(joint.extract().axis, dtype=float)
        else:
            raise ConfigError(f"joint {model.names[i]!r} is {kind}; only revolute joints are supported")
        row = packed[i - 1]
        placement, inertia = model.jointPlacements[i], model.inertias[i]
        row[_PR:_PP] = placement.rotation.ravel()
        row[_PP:_AX] = placement.translation
        row[_AX:_MASS] = axis / np.linalg.norm(axis)
        row[_MASS] = inertia.mass
        row[_COM:_INERTIA] = inertia.lever
        row[_INERTIA:ROW] = inertia.inertia.ravel()
    frame = model.frames[tcp_frame_id]
    if frame.parentJoint != N_JOINTS:
        raise ConfigError(f"the TCP frame must hang on the last joint, it hangs on joint {frame.parentJoint}")
    packed[N_JOINTS, _TCP_R:_TCP_P] = frame.placement.rotation.ravel()
    packed[N_JOINTS, _TCP_P:_GRAVITY] = frame.placement.translation
    packed[N_JOINTS, _GRAVITY:_GRAVITY + 3] = model.gravity.linear
    return packed


@njit(cache=True)
def unpack(buffer):
    """The views ``(p, R, J, Jdot, M, M_inv, C, g, Lam, JM_inv, twist)`` (:data:`FIELDS`) of a
    dynamics buffer, in compiled code and from Python."""
    return (buffer[0:3], buffer[3:12].reshape(3, 3), buffer[12:54].reshape(6, 7), buffer[54:96].reshape(6, 7),
            buffer[96:145].reshape(7, 7), buffer[145:194].reshape(7, 7), buffer[194:243].reshape(7, 7),
            buffer[243:250], buffer[250:286].reshape(6, 6), buffer[286:328].reshape(6, 7), buffer[328:334])


@njit(cache=True, inline="always")
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True, inline="always")
def _dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@njit(cache=True, inline="always")
def _motion_cross(V, S, out):
    """``out = V x S`` for motions ``[v; w]``: ``[w x s_v + v x s_w; w x s_w]``."""
    w0, w1, w2, v0, v1, v2 = V[3], V[4], V[5], V[0], V[1], V[2]
    out[0] = w1 * S[2] - w2 * S[1] + v1 * S[5] - v2 * S[4]
    out[1] = w2 * S[0] - w0 * S[2] + v2 * S[3] - v0 * S[5]
    out[2] = w0 * S[1] - w1 * S[0] + v0 * S[4] - v1 * S[3]
    out[3] = w1 * S[5] - w2 * S[4]
    out[4] = w2 * S[3] - w0 * S[5]
    out[5] = w0 * S[4] - w1 * S[3]


@njit(cache=True, inline="always")
def _add_spatial_inertia(m, c, Ic, out):
    """``out += [[m 1, -m [c]x], [m [c]x, Ic - m [c]x [c]x]]``: the spatial inertia of mass
    ``m``, centre ``c`` and rotational inertia ``Ic`` about it (base axes) at the base origin."""
    c0, c1, c2 = c[0], c[1], c[2]
    for a in range(3):
        out[a, a] += m
    cx = (0.0, -c2, c1, c2, 0.0, -c0, -c1, c0, 0.0)  # [c]x, row-major
    for a in range(3):
        for b in range(3):
            out[3 + a, b] += m * cx[3 * a + b]  # m [c]x
            out[b, 3 + a] += m * cx[3 * a + b]  # its transpose, -m [c]x
    # Ic - m [c]x [c]x = Ic + m (|c|^2 1 - c c^T)
    cc = c0 * c0 + c1 * c1 + c2 * c2
    for a in range(3):
        for b in range(3):
            out[3 + a, 3 + b] += Ic[a, b] - m * c[a] * c[b]
        out[3 + a, 3 + a] += m * cc


@njit(cache=True, inline="always")
def _add_coriolis_block(Y, V, out, T, h):
    """``out += B = (V x* Y - Y V x + (Y V) xbar*) / 2`` (6, 6) of a body with velocity ``V``
    and spatial inertia ``Y``. With ``T = Y (V x)`` and ``V x* = -(V x)^T``, ``Y`` symmetric:
    ``V x* Y - Y V x = -(T + T^T)``; row ``a`` of ``T`` is ``[Y_a,v x w, Y_a,v x v + Y_a,w x w]``.
    ``T`` (6, 6) and ``h`` (6,) are scratch."""
    w0, w1, w2, v0, v1, v2 = V[3], V[4], V[5], V[0], V[1], V[2]
    for a in range(6):
        x0, x1, x2, y0, y1, y2 = Y[a, 0], Y[a, 1], Y[a, 2], Y[a, 3], Y[a, 4], Y[a, 5]
        T[a, 0] = x1 * w2 - x2 * w1
        T[a, 1] = x2 * w0 - x0 * w2
        T[a, 2] = x0 * w1 - x1 * w0
        T[a, 3] = x1 * v2 - x2 * v1 + y1 * w2 - y2 * w1
        T[a, 4] = x2 * v0 - x0 * v2 + y2 * w0 - y0 * w2
        T[a, 5] = x0 * v1 - x1 * v0 + y0 * w1 - y1 * w0
    matvec_into(Y, V, h)  # momentum [f; n]
    f0, f1, f2, n0, n1, n2 = h[0], h[1], h[2], h[3], h[4], h[5]
    for a in range(6):
        for b in range(6):
            out[a, b] -= 0.5 * (T[a, b] + T[b, a])
    # (Y V) xbar*: x -> x x* h = [w_x x f; w_x x n + v_x x f], skew.
    out[0, 4] += 0.5 * f2
    out[0, 5] -= 0.5 * f1
    out[1, 3] -= 0.5 * f2
    out[1, 5] += 0.5 * f0
    out[2, 3] += 0.5 * f1
    out[2, 4] -= 0.5 * f0
    out[3, 1] += 0.5 * f2
    out[3, 2] -= 0.5 * f1
    out[3, 4] += 0.5 * n2
    out[3, 5] -= 0.5 * n1
    out[4, 0] -= 0.5 * f2
    out[4, 2] += 0.5 * f0
    out[4, 3] -= 0.5 * n2
    out[4, 5] += 0.5 * n0
    out[5, 0] += 0.5 * f1
    out[5, 1] -= 0.5 * f0
    out[5, 3] += 0.5 * n1
    out[5, 4] -= 0.5 * n0


@njit(cache=True)
def chain_dynamics(chain, q, dq, out):
    """Fill the flat buffer ``out`` (:func:`unpack`) at joint positions ``q`` [rad] and
    velocities ``dq`` [rad/s] of the packed ``chain`` (:func:`pack_chain`)."""
    n = N_JOINTS
    p, R, J, Jdot, M, M_inv, C, g, Lam, JM_inv, twist = unpack(out)

    S = np.empty((n, 6))
    Sdot = np.empty((n, 6))
    Ic = np.zeros((n, 6, 6))  # body inertias, then composites (backward sum)
    Bc = np.zeros((n, 6, 6))
    V = np.zeros(6)
    Rw = np.eye(3)
    pw = np.zeros(3)
    Rtmp = np.empty((3, 3))
    Rj = np.empty((3, 3))
    vec = np.empty(3)
    Iw = np.empty((3, 3))
    T = np.empty((6, 6))  # scratch of _add_coriolis_block
    h = np.empty(6)
    for i in range(n):
        row = chain[i]
        Rp = row[_PR:_PP].reshape(3, 3)
        axis = row[_AX:_MASS]
        # Base pose of joint i's frame: parent pose * placement * Rot(axis, q_i) (Rodrigues).
        matvec_into(Rw, row[_PP:_AX], vec)
        pw += vec
        s, c1 = np.sin(q[i]), 1.0 - np.cos(q[i])
        x, y, zz = axis[0], axis[1], axis[2]
        Rj[0, 0] = 1.0 - c1 * (y * y + zz * zz)
        Rj[1, 1] = 1.0 - c1 * (x * x + zz * zz)
        Rj[2, 2] = 1.0 - c1 * (x * x + y * y)
        Rj[0, 1] = c1 * x * y - s * zz
        Rj[1, 0] = c1 * x * y + s * zz
        Rj[0, 2] = c1 * x * zz + s * y
        Rj[2, 0] = c1 * x * zz - s * y
        Rj[1, 2] = c1 * y * zz - s * x
        Rj[2, 1] = c1 * y * zz + s * x
        matmul_into(Rw, Rp, Rtmp)
        matmul_into(Rtmp, Rj, Rw)
        matvec_into(Rw, axis, vec)
        S[i, 3:] = vec
        _cross(pw, vec, S[i, :3])
        for a in range(6):
            V[a] += S[i, a] * dq[i]
        _motion_cross(V, S[i], Sdot[i])
        matvec_into(Rw, row[_COM:_INERTIA], vec)
        vec += pw
        matmul_into(Rw, row[_INERTIA:ROW].reshape(3, 3), Rtmp)
        matmul_into(Rtmp, Rw.T, Iw)
        _add_spatial_inertia(row[_MASS], vec, Iw, Ic[i])
        _add_coriolis_block(Ic[i], V, Bc[i], T, h)
    for i in range(n - 2, -1, -1):
        Ic[i] += Ic[i + 1]
        Bc[i] += Bc[i + 1]

    tcp = chain[n]
    matmul_into(Rw, tcp[_TCP_R:_TCP_P].reshape(3, 3), R)
    matvec_into(Rw, tcp[_TCP_P:_GRAVITY], vec)
    for a in range(3):
        p[a] = pw[a] + vec[a]
    a_g = np.zeros(6)
    a_g[:3] = -tcp[_GRAVITY:_GRAVITY + 3]
    IcS = np.empty(6)
    BcTS = np.empty(6)
    w_k = np.empty(6)
    tmp6 = np.empty(6)
    for k in range(n):
        matvec_into(Ic[k], S[k], IcS)  # Ic symmetric: also Ic^T S
        matvec_into(Bc[k].T, S[k], BcTS)
        g[k] = _dot6(IcS, a_g)
        for j in range(k + 1):
            M[k, j] = M[j, k] = _dot6(S[j], IcS)  # m = k >= j
            C[k, j] = _dot6(IcS, Sdot[j]) + _dot6(BcTS, S[j])
        matvec_into(Ic[k], Sdot[k], w_k)
        matvec_into(Bc[k], S[k], tmp6)
        w_k += tmp6
        for j in range(k):
            C[j, k] = _dot6(S[j], w_k)

    # TCP Jacobian and its time derivative (LOCAL_WORLD_ALIGNED: point p, base axes).
    col = np.empty(3)
    for j in range(n):
        _cross(S[j, 3:], p, col)
        for a in range(3):
            J[a, j] = S[j, a] + col[a]
            J[3 + a, j] = S[j, 3 + a]
    matvec_into(J, dq, twist)
    pdot = twist[:3].copy()
    tmp = np.empty(3)
    for j in range(n):
        _cross(Sdot[j, 3:], p, col)
        _cross(S[j, 3:], pdot, tmp)
        for a in range(3):
            Jdot[a, j] = Sdot[j, a] + col[a] + tmp[a]
            Jdot[3 + a, j] = Sdot[j, 3 + a]

    spd_inverse_into(M, M_inv)
    matmul_into(J, M_inv, JM_inv)
    A = np.empty((6, 6))
    matmul_into(JM_inv, J.T, A)
    spd_inverse_into(A, Lam)
