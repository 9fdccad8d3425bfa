"""Explicit state and one classical Runge-Kutta step of the swimmer alone.

State ``y = [r (3), q (4)]``: head centre in the lab (m) and the body -> lab unit
quaternion. The tail phase is not a state: ``phi(t) = phi_0 + Omega_tail t``.
"""

import numpy as np

from mtbsim.model.field import FieldSpec, field_at
from mtbsim.model.swimmer import SwimmerConsts, Workspace, swimmer_velocity
from mtbsim.physics.jit import njit
from mtbsim.physics.linalg import quat_rate
from mtbsim.physics.typing import FloatArray

N_STATE = 7


@njit(entry=True, cache=True, error_model="numpy", inline="always")
def swimmer_rhs(t: float, y: FloatArray, phase0: float, spec: FieldSpec, P: SwimmerConsts,
                W: Workspace, B: FloatArray, G: FloatArray, h_implicit: float, v: FloatArray,
                dy: FloatArray) -> int:
    """``dy/dt`` of the swimmer state at ``t``; also leaves ``v``, ``B``, ``G`` set.

    Returns the number of wall contact points.
    """
    r = y[0:3]
    q = y[3:7]
    field_at(t, r, spec, B, G)
    n = swimmer_velocity(r, q, phase0 + P.tail_rate * t, B, G, P, W, h_implicit, v)
    for i in range(3):
        dy[i] = v[i]
    quat_rate(q, v[3:6], dy[3:7])
    return n


@njit(cache=True, error_model="numpy")
def rk4_stages(t: float, y: FloatArray, dt: float, phase0: float, spec: FieldSpec,
               spec_end: FieldSpec, P: SwimmerConsts, W: Workspace, B: FloatArray,
               G: FloatArray, v: FloatArray, k: FloatArray, ytmp: FloatArray, first: int,
               last: int) -> int:
    """Stages ``first`` .. ``last`` (0-3) of a classical RK4 step of length ``dt`` (s),
    starting at ``(t, y)``, into ``k`` (4, 7); after stage 3, ``y`` is advanced in place
    and its quaternion renormalised. Returns the wall contact points of the last stage.

    A caller that moves the field source between the stages calls stage 0 alone, then
    stages 1-3: stages 0-2 use ``spec`` (stage 0 its pose at ``t``, stages 1 and 2 at
    ``t + dt/2``), stage 3 ``spec_end``. ``ytmp`` (7,) is scratch. The contact springs
    are treated linearly implicitly with step ``dt``. One loop over the stages, so that
    the evaluation is compiled once.
    """
    n = y.shape[0]
    contacts = 0
    for stage in range(first, last + 1):
        c = 0.0
        if stage == 0:
            for i in range(n):
                ytmp[i] = y[i]
        else:
            c = 0.5 if stage < 3 else 1.0
            for i in range(n):
                ytmp[i] = y[i] + c * dt * k[stage - 1, i]
        source = spec if stage < 3 else spec_end
        contacts = swimmer_rhs(t + c * dt, ytmp, phase0, source, P, W, B, G, dt, v,
                               k[stage])
    if last == 3:
        for i in range(n):
            y[i] += dt / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
        s = np.sqrt(y[3] ** 2 + y[4] ** 2 + y[5] ** 2 + y[6] ** 2)
        for i in range(3, 7):
            y[i] /= s
    return contacts


@njit(cache=True, error_model="numpy")
def yaw_rate(q: FloatArray, omega: FloatArray) -> float:
    """Rate of change of :func:`body_yaw`, rad/s, for the lab angular velocity ``omega``.

    With the body axis ``e`` in the lab, ``de/dt = omega x e`` and
    ``d/dt atan2(e_y, e_x) = (e_x de_y - e_y de_x) / (e_x^2 + e_y^2)``.
    """
    w, x, y, z = q[0], q[1], q[2], q[3]
    ex = 1.0 - 2.0 * (y * y + z * z)
    ey = 2.0 * (x * y + w * z)
    ez = 2.0 * (x * z - w * y)
    dex = omega[1] * ez - omega[2] * ey
    dey = omega[2] * ex - omega[0] * ez
    return (ex * dey - ey * dex) / (ex * ex + ey * ey)


@njit(entry=True, cache=True, error_model="numpy")
def body_yaw(q: FloatArray) -> float:
    """Yaw of the body axis (body +x) in the lab, rad in (-pi, pi]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return np.arctan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))
