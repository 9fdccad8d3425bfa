"""Closed-loop set-up and the paper's metrics."""

import numpy as np

from mtbsim.model.arm import make_arm_consts
from mtbsim.model.field import MAGNET, FieldSpec
from mtbsim.model.scenario import Scenario
from mtbsim.model.swimmer import make_consts, make_workspace
from mtbsim.physics.dh import ppr_inverse_kinematics
from mtbsim.simulate.hydro_cache import hydro_table_for

JOINTS = ("d1", "d2", "theta3")


def setup(scenario: Scenario):
    """Compiled constants, initial joint states and the two magnet field specs."""
    init = scenario.initial
    P = make_consts(scenario.swimmer, scenario.fluid, scenario.wall,
                    hydro_table_for(scenario))
    W = make_workspace(P)
    pos = np.array(init.position, float)
    A = make_arm_consts(scenario.arm, scenario.control, [0.0, 0.0, pos[2]])
    q0 = np.zeros(3)
    ppr_inverse_kinematics(A.base, A.table, pos[0], pos[1], init.yaw, q0, np.zeros((4, 4)))
    joints = np.zeros((3, 3))
    joints[:, 0] = q0
    specs = tuple(
        FieldSpec(kind=MAGNET, times=np.zeros(1), vectors=np.zeros((1, 3)),
                  rotation=np.zeros(3), centre=np.zeros(3), R_mag=np.eye(3),
                  dimension=A.dimension, magnetization=A.magnetization)
        for _ in range(2))
    return P, W, A, joints, specs


def metrics(acc: np.ndarray) -> dict:
    """The paper's metrics from the run's accumulators (SI units in the key names)."""
    n = max(acc[6], 1.0)
    T = acc[19]
    per_joint = lambda a: dict(zip(JOINTS, map(float, a), strict=True))  # noqa: E731
    return {
        "simulated_time_s": float(T),
        "position_error_max_m": {"x": float(acc[0]), "y": float(acc[1])},
        "position_error_rms_m": {"x": float(np.sqrt(acc[2] / n)),
                                 "y": float(np.sqrt(acc[3] / n))},
        "heading_error_max_rad": float(acc[4]),
        "heading_error_rms_rad": float(np.sqrt(acc[5] / n)),
        "motor_current_peak_A": per_joint(acc[7:10]),
        "pwm_active_fraction": per_joint(acc[10:13] / T),
        "electrical_energy_J": float(np.sum(acc[13:16])),
        "electrical_energy_per_joint_J": per_joint(acc[13:16]),
        "dissipated_energy_J": float(np.sum(acc[16:19])),
    }
