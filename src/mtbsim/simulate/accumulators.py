"""The layouts of the run's accumulators: every index by name, beside its count.

The closed loop's accumulators (``LoopState.acc``, ``N_METRICS`` long; ``M_*``) and the
rig's (``RigState.acc``, ``N_RIG`` long; ``RIG_*``). A per-joint entry is the first of
three, in the joint order ``[d1, d2, theta3]`` (``M_ON_TIME + j``; :func:`per_joint`
its slice for the read-out). The names are module-level ints, which numba folds as
constants in the compiled loops. A new metric takes a name here (the next free index,
the count raised by its width), the line of the loop that fills it and the line of its
read-out (``simulate/closed_loop_sim.py`` or ``simulate/rig.py``); nothing else
renumbers.
"""

from mtbsim.physics.jit import njit
from mtbsim.physics.typing import FloatArray

N_JOINTS = 3
"""Joints of the arm, ``[d1, d2, theta3]``: the width of a per-joint entry."""

# --- the closed loop's accumulators (``LoopState.acc``) --------------------------------

M_POS_ERR_MAX_X = 0
"""Max |e_x| of the magnet's position under the cell, m."""
M_POS_ERR_MAX_Y = 1
"""Max |e_y|, m."""
M_POS_ERR_SQ_X = 2
"""Sum of e_x^2 over the error samples, m^2."""
M_POS_ERR_SQ_Y = 3
"""Sum of e_y^2, m^2."""
M_HEADING_ERR_MAX = 4
"""Max |e_theta|, rad."""
M_HEADING_ERR_SQ = 5
"""Sum of e_theta^2, rad^2."""
M_SAMPLES = 6
"""Number of error samples (swimmer steps after the first)."""
M_CURRENT_PEAK = 7
"""[7:10]: peak |I| of each motor, A."""
M_ON_TIME = 10
"""[10:13]: PWM on-time of each drive, s (averaged PWM: the duty's integral)."""
M_ENERGY_IN = 13
"""[13:16]: electrical energy ``int V I dt`` into each drive, J."""
M_RESISTIVE = 16
"""[16:19]: resistive loss of each winding, J."""
M_TIME = 19
"""Simulated time, s (set when the run ends or is read out)."""
M_CHARGE = 20
"""[20:23]: charge ``int I dt`` of each motor, C."""
M_IMPACT = 23
"""[23:26]: energy lost in the impacts on each joint's limits, J."""
M_LIMIT_WORK = 26
"""[26:29]: work each joint did on its moving limits, J."""
M_STORED_START = 29
"""[29:32]: stored energy of each joint at the start, J (``_stored_energy``)."""
M_STORED_END = 32
"""[32:35]: stored energy of each joint at the end, J."""
M_GAP_MIN = 35
"""Min wall gap over the swimmer steps, m (``inf``: no wall)."""
M_GAP_MAX = 36
"""Max wall gap, m (``-inf``: no wall)."""
M_GAP_FINAL = 37
"""Final wall gap, m."""
M_TEMPERATURE_RISE = 38
"""[38:44]: the motors' winding and housing temperature rises over ambient,
``[w_d1, h_d1, w_d2, h_d2, w_theta3, h_theta3]``, K (the thermal state)."""
M_WINDING_PEAK = 44
"""[44:47]: peak winding temperature rise of each motor, K."""
M_CURRENT_LIMITED = 47
"""[47:50]: time during which each amplifier held its motor's current at the limit, s."""
M_LEAD_LIMITED = 50
"""Time during which the heading command sat at its lead limit, s."""
M_AMBIENT = 51
"""The motors' ambient temperature, K (set at the first step)."""
M_RISE_MAX = 52
"""The winding's maximum temperature rise over ambient, K (set at the first step)."""
M_PEAK_LIMIT = 53
"""The amplifiers' peak current limit, A (``inf``: none; set at the first step)."""
M_CELL_RATE = 54
"""The cell's yaw rate low-passed over ``LEAD_RATE_FILTER`` (the lead clamp's
``sw_rate``, rad/s; a state, not a metric)."""
N_METRICS = 55
"""Length of the closed loop's accumulators (``M_CELL_RATE`` + 1)."""

# --- the rig's accumulators (``RigState.acc``) ----------------------------------------

RIG_STEPS = 0
"""Swimmer steps monitored."""
RIG_EST_SQ_X = 1
"""Sum of squared position estimation errors in x, m^2."""
RIG_EST_SQ_Y = 2
"""In y, m^2."""
RIG_HEADING_EST_SQ = 3
"""Sum of squared heading estimation errors, rad^2."""
RIG_LOST = 4
"""1 when the cell left the field of view (the run ends), else 0."""
RIG_LOST_TIME = 5
"""Time the cell left the field of view, s."""
RIG_CROSS_SQ = 6
"""Sum of the squared true cross-track error, m^2 (until the path is complete)."""
RIG_CROSS_MAX = 7
"""Its max, m."""
RIG_COMPLETE_TIME = 8
"""Time the path was complete, s (-1: not)."""
RIG_PROGRESS = 9
"""True progress along the path, m."""
RIG_ARRIVAL_TIME = 10
"""Time of arrival at the target, s (-1: not)."""
RIG_HOLD_MAX = 11
"""Max distance from the target after arrival, m."""
RIG_FINAL_DISTANCE = 12
"""Final distance to the path's end or the target, m."""
RIG_FRAMES = 13
"""Frames delivered by the camera."""
RIG_PATH_STEPS = 14
"""Swimmer steps on the path (until complete): the cross-track error's samples."""
N_RIG = 16
"""Length of the rig's accumulators (one spare entry after ``RIG_PATH_STEPS``)."""


def per_joint(first: int) -> slice:
    """The slice of the per-joint entry that starts at ``first`` (``M_ON_TIME`` ...)."""
    return slice(first, first + N_JOINTS)


@njit(cache=True, error_model="numpy", inline="always")
def drawn_energy(acc: FloatArray) -> float:
    """The energy the three drives have drawn so far, J: the per-joint accumulators
    ``acc[per_joint(M_ENERGY_IN)]`` summed in the joint order (``np.sum``'s order for
    three values)."""
    return acc[M_ENERGY_IN] + acc[M_ENERGY_IN + 1] + acc[M_ENERGY_IN + 2]
