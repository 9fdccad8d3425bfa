"""The run loops' costliest compiled callees, with arguments of the types the loops pass.

A cold compilation of a run loop compiles everything it calls, one function after the
other. :func:`loop_callees` names the largest independent parts of that work, each with
example arguments of exactly the types the loop passes (a compiled function is compiled
once per signature): a second process compiles them from these while the first compiles
the loop, which then loads them from numba's cache (``mtbsim.app.run.kernels``). The
examples need the swimmer's constants and a field spec only, no arm kernel, so that the
second process starts at once. The values are never used: only their types (an
argument that the loop passes as a constant is given as numba's literal type of it).

``tests/test_compile_once.py`` checks that the loops call each of them with these
types and no other (a change of a call site shows there, not as a slower compile).
"""

from collections.abc import Callable

import numpy as np
from numba import types

from mtbsim.model.field import FieldSpec
from mtbsim.model.swimmer import SwimmerConsts, make_workspace
from mtbsim.physics.joint_limits import N_LIMIT_ENERGIES, limited_segment
from mtbsim.simulate.swimmer_step import N_STATE, rk4_finish
from mtbsim.simulate.thermal import make_noise, noise_work, thermal_kick


def loop_callees(mode: str, P: SwimmerConsts,
                 spec: FieldSpec) -> list[tuple[Callable, tuple]]:
    """``(compiled function, example arguments)`` for the run loop of ``mode``
    ("closed-loop" or "swimmer"), in the order a second process should compile them.

    The first ones are those the loop reaches last (the RK4 stages, the thermal
    increment), so that the two processes meet in the middle.
    """
    y, B, G, v = np.zeros(N_STATE), np.zeros(3), np.zeros((3, 3)), np.zeros(6)
    k, ytmp = np.zeros((4, N_STATE)), np.zeros(N_STATE)
    W = make_workspace(P)
    N, NW = make_noise(True, 300.0, 0, P), noise_work(P)
    step, t, dt, phase0 = 0, 0.0, 1e-4, 0.0
    # the closed loop passes a flag, the swimmer's loop the constant False: a literal
    have_L0 = True if mode == "closed-loop" else types.literal(False)
    calls = [(rk4_finish, (t, y, dt, phase0, spec, spec, P, W, B, G, v, k, ytmp)),
             (thermal_kick, (y, dt, step, phase0, P, N, NW, have_L0))]
    if mode == "closed-loop":  # a joint against its moving limits over a PWM segment
        x, en, xt, work = np.zeros(3), np.zeros(N_LIMIT_ENERGIES), np.zeros(3), \
            np.empty((8, 3, 4))
        calls.append((limited_segment, (x, 0.0, dt, 0.0, -np.inf, 0.0, np.inf, 0.0, 0.5,
                                        dt, 1.0, 1.0, 1.0, 1.0, 1e-3, en, xt, work)))
    return calls
