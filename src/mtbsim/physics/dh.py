"""Denavit-Hartenberg kinematics and the PPR arm of the paper (Table I).

Standard DH convention (Spong, Hutchinson & Vidyasagar, "Robot Modeling and Control",
2006, §3.2): the transform from frame i-1 to frame i is

    A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i),

a revolute joint adds its coordinate to ``theta_i``, a prismatic one to ``d_i``.
Homogeneous transforms are 4x4, ``T_ab`` maps frame-b coordinates to frame-a ones.

PPR arm (paper Table I): rows ``(alpha, a, d, theta)`` =
``(-pi/2, 0, d1, 0)``, ``(-pi/2, 0, d2, pi/2)``, ``(0, 0, 0.02 m, theta3)``.
Multiplying out A_1 A_2 A_3 gives, in the DH base frame 0:

- ``d1`` translates the tool along ``+z0``;
- frame 1 has ``z1 = +y0``, so ``d2`` translates along ``+y0``;
- frame 2 has ``x2 = -z0``, ``y2 = -y0``, ``z2 = -x0``: ``theta3`` turns the tool about
  ``-x0``, and the tool origin sits 0.02 m along ``-x0`` from the frame-2 origin;
- the tool x axis at ``theta3 = 0`` is ``-z0``. The tool position does not depend on
  ``theta3`` (the offset lies on the rotation axis).

Lab placement (``ppr_base_rotation``): the tool z axis is to point up (``+z_lab``), so
``-x0 = +z_lab``; then ``theta3 > 0`` is a counter-clockwise turn seen from above (lab
yaw) and ``d = 0.02 m`` is the height of the magnet centre above the frame-2 origin.
Choosing ``+y0 = +x_lab`` (``d2`` moves the magnet along ``+x_lab``) forces
``z0 = x0 x y0 = -z_lab x x_lab = -y_lab`` for a proper rotation: ``d1`` moves the
magnet along ``-y_lab``. (A proper rotation with the tool up cannot give ``d1 -> +y_lab`` and
``d2 -> +x_lab`` together: that needs ``z0 = +y_lab``, ``y0 = +x_lab``, ``x0 = -z_lab``,
whose determinant is -1. The only other proper choice with the tool up is
``d1 -> +y_lab``, ``d2 -> -x_lab``.) With this base the tool x axis at ``theta3 = 0``
points along ``+y_lab``.
"""

import numpy as np

from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray, IntArray

REVOLUTE = 0
"""Joint type code: the joint coordinate adds to the DH ``theta`` (rad)."""
PRISMATIC = 1
"""Joint type code: the joint coordinate adds to the DH ``d`` (m)."""

PPR_MAGNET_OFFSET = 0.02
"""Table I: DH ``d`` of the third link, m (magnet centre above the frame-2 origin)."""


@njit(cache=True)
def dh_transform(alpha: float, a: float, d: float, theta: float, out: FloatArray) -> None:
    """Standard DH link transform ``A = Rz(theta) Tz(d) Tx(a) Rx(alpha)``.

    Parameters
    ----------
    alpha : float
        Link twist, rad.
    a : float
        Link length, m.
    d : float
        Link offset, m.
    theta : float
        Joint angle, rad.
    out : ndarray, shape (4, 4)
        Overwritten with ``T_{i-1, i}``.
    """
    ct = np.cos(theta)
    st = np.sin(theta)
    ca = np.cos(alpha)
    sa = np.sin(alpha)
    out[0, 0] = ct
    out[0, 1] = -st * ca
    out[0, 2] = st * sa
    out[0, 3] = a * ct
    out[1, 0] = st
    out[1, 1] = ct * ca
    out[1, 2] = -ct * sa
    out[1, 3] = a * st
    out[2, 0] = 0.0
    out[2, 1] = sa
    out[2, 2] = ca
    out[2, 3] = d
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def _right_multiply_dh(T, alpha, a, d, theta):
    """``T <- T @ A(alpha, a, d, theta)`` in place, row by row (no scratch)."""
    ct = np.cos(theta)
    st = np.sin(theta)
    ca = np.cos(alpha)
    sa = np.sin(alpha)
    for i in range(4):
        r0 = T[i, 0]
        r1 = T[i, 1]
        r2 = T[i, 2]
        r3 = T[i, 3]
        c = r0 * ct + r1 * st
        s = r1 * ct - r0 * st
        T[i, 0] = c
        T[i, 1] = ca * s + sa * r2
        T[i, 2] = ca * r2 - sa * s
        T[i, 3] = a * c + d * r2 + r3


@njit(entry=True, cache=True)
def forward_kinematics(table: FloatArray, joint_types: IntArray | tuple[int, ...], q: FloatArray,
                       base: FloatArray, out: FloatArray) -> None:
    """Lab <- tool transform of a serial DH chain.

    Parameters
    ----------
    table : ndarray, shape (n, 4)
        Rows ``[alpha, a, d, theta]`` (rad, m, m, rad): the constant parts.
    joint_types : ndarray or tuple of int, length n
        ``REVOLUTE`` (q adds to theta) or ``PRISMATIC`` (q adds to d).
    q : ndarray, shape (n,)
        Joint coordinates (rad or m).
    base : ndarray, shape (4, 4)
        Lab <- DH-base-frame transform.
    out : ndarray, shape (4, 4)
        Overwritten with ``base @ A_1 ... A_n``.
    """
    for i in range(4):
        for j in range(4):
            out[i, j] = base[i, j]
    for i in range(table.shape[0]):
        d = table[i, 2]
        theta = table[i, 3]
        if joint_types[i] == REVOLUTE:
            theta += q[i]
        elif joint_types[i] == PRISMATIC:
            d += q[i]
        else:
            raise ValueError("joint type must be REVOLUTE (0) or PRISMATIC (1)")
        _right_multiply_dh(out, table[i, 0], table[i, 1], d, theta)


def tool_pose(table: FloatArray, joint_types: IntArray | tuple[int, ...], q: FloatArray,
              base: FloatArray) -> FloatArray:
    """Allocating wrapper of ``forward_kinematics``: returns the (4, 4) lab <- tool transform."""
    out = np.empty((4, 4))
    forward_kinematics(
        np.asarray(table, dtype=np.float64), np.asarray(joint_types, dtype=np.int64),
        np.asarray(q, dtype=np.float64), np.asarray(base, dtype=np.float64), out,
    )
    return out


def ppr_dh_table(magnet_offset: float = PPR_MAGNET_OFFSET) -> FloatArray:
    """Constant parts of the paper's Table I, shape (3, 4), rows ``[alpha, a, d, theta]``.

    The joint coordinates ``q = [d1, d2, theta3]`` are added by ``forward_kinematics``
    with ``ppr_joint_types()``.
    """
    return np.array([
        [-np.pi / 2, 0.0, 0.0, 0.0],
        [-np.pi / 2, 0.0, 0.0, np.pi / 2],
        [0.0, 0.0, magnet_offset, 0.0],
    ])


def ppr_joint_types() -> IntArray:
    """Joint types of the PPR arm: ``[PRISMATIC, PRISMATIC, REVOLUTE]`` (int64)."""
    return np.array([PRISMATIC, PRISMATIC, REVOLUTE], dtype=np.int64)


def ppr_base_rotation() -> FloatArray:
    """Lab <- DH-base rotation of the PPR arm (columns: ``x0, y0, z0`` in the lab).

    ``x0 = -z_lab`` (tool z up), ``y0 = +x_lab`` (``d2``), ``z0 = -y_lab`` (``d1``);
    see the module docstring for why ``d1`` must then move along ``-y_lab``.
    """
    return np.array([
        [0.0, 1.0, 0.0],
        [0.0, 0.0, -1.0],
        [-1.0, 0.0, 0.0],
    ])


def ppr_base(origin: FloatArray) -> FloatArray:
    """Lab <- DH-base transform of the PPR arm with the base origin at ``origin`` (m).

    At ``q = 0`` the frame-2 origin coincides with the base origin and stays at its
    height for all ``q``; put it at the swimmer's height so that the magnet centre is
    ``magnet_offset`` above the swimmer.
    """
    T = np.eye(4)
    T[:3, :3] = ppr_base_rotation()
    T[:3, 3] = origin
    return T


@njit(entry=True, cache=True)
def ppr_ik_coefficients(base: FloatArray, table: FloatArray, out7: FloatArray,
                        work: FloatArray) -> None:
    """Affine inverse-kinematics map of the PPR arm, from the DH forward kinematics.

    Writes ``out7 = [p0x, p0y, e1x, e1y, e2x, e2y, turn]``: the tool origin at
    ``q = 0``, the horizontal displacements per unit ``d1`` and ``d2``, and the sign of
    the yaw turn per unit ``theta3`` (+1: axis up). ``work`` (4, 4) is scratch.

    Notes
    -----
    Prismatic joints do not rotate the chain, so the tool origin is affine in
    ``(d1, d2)``: ``p(q) = p(0) + d1 e1 + d2 e2`` with ``e_i = p(unit_i) - p(0)``, all
    evaluated by ``forward_kinematics``. The tool turns about its vertical z axis with
    ``theta3``; the sign comes from FK at ``theta3 = 0`` and ``pi/2``.
    """
    types = np.array((PRISMATIC, PRISMATIC, REVOLUTE))  # the loop's type: one compilation
    q = np.zeros(3)
    forward_kinematics(table, types, q, base, work)
    px, py = work[0, 3], work[1, 3]
    hx, hy = work[0, 0], work[1, 0]
    q[0] = 1.0
    forward_kinematics(table, types, q, base, work)
    out7[2], out7[3] = work[0, 3] - px, work[1, 3] - py
    q[0] = 0.0
    q[1] = 1.0
    forward_kinematics(table, types, q, base, work)
    out7[4], out7[5] = work[0, 3] - px, work[1, 3] - py
    q[1] = 0.0
    q[2] = 0.5 * np.pi
    forward_kinematics(table, types, q, base, work)
    turn = hx * work[1, 0] - hy * work[0, 0]
    det = out7[2] * out7[5] - out7[3] * out7[4]
    if det == 0.0 or turn == 0.0:
        raise ValueError("PPR arm: prismatic axes or yaw axis not set up as documented")
    out7[0], out7[1] = px, py
    out7[6] = 1.0 if turn > 0.0 else -1.0


@njit(entry=True, cache=True)
def ppr_ik_apply(coef: FloatArray, x: float, y: float, yaw: float, out3: FloatArray) -> None:
    """Joint values ``[d1, d2, theta3]`` for a tool position and heading (lab), given
    the map of :func:`ppr_ik_coefficients` (Cramer's rule on the 2x2 system)."""
    e1x, e1y, e2x, e2y = coef[2], coef[3], coef[4], coef[5]
    det = e1x * e2y - e1y * e2x
    rx = x - coef[0]
    ry = y - coef[1]
    out3[0] = (rx * e2y - ry * e2x) / det
    out3[1] = (e1x * ry - e1y * rx) / det
    out3[2] = coef[6] * yaw


@njit(entry=True, cache=True)
def ppr_inverse_kinematics(base: FloatArray, table: FloatArray, x: float, y: float, yaw: float,
                           out3: FloatArray, work: FloatArray) -> None:
    """Joint values of the PPR arm for a tool position and heading in the lab.

    Parameters
    ----------
    base : ndarray, shape (4, 4)
        Lab <- DH-base transform (e.g. ``ppr_base``); the third joint axis must be
        vertical.
    table : ndarray, shape (3, 4)
        DH table of the PPR arm (``ppr_dh_table``).
    x, y : float
        Lab position of the vertical projection of the tool origin, m.
    yaw : float
        Tool heading, rad: lab yaw of the tool x axis minus its value at ``theta3 = 0``
        (counter-clockwise seen from above). Not wrapped.
    out3 : ndarray, shape (3,)
        Overwritten with ``[d1, d2, theta3]`` (m, m, rad).
    work : ndarray, shape (4, 4)
        Scratch.

    Notes
    -----
    :func:`ppr_ik_coefficients` then :func:`ppr_ik_apply`; a run computes the
    coefficients once and applies them at every control step.
    """
    coef = np.zeros(7)
    ppr_ik_coefficients(base, table, coef, work)
    ppr_ik_apply(coef, x, y, yaw, out3)
