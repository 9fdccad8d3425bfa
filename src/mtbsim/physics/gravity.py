"""Weight and buoyancy of the swimmer's head (paper eq. 6)."""

from mtbsim.physics.jit import njit

STANDARD_GRAVITY = 9.80665
"""Standard acceleration of gravity, m/s^2 (CGPM 1901, exact by definition)."""


@njit(entry=True, cache=True)
def net_weight(volume: float, rho_body: float, rho_fluid: float, g: float) -> float:
    """Vertical force of weight plus buoyancy, N (negative: sinks).

    ``F_z = -V (rho_body - rho_fluid) g`` with gravity along lab -z (paper eq. 6).
    Acting at the centre of volume (the head centre, the reference point), so its
    torque about the reference is zero.
    """
    return -volume * (rho_body - rho_fluid) * g
