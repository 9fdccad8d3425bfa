"""Closed-loop set-up and the paper's metrics."""

import numpy as np

from mtbsim.model.arm import make_arm_consts
from mtbsim.model.field import MAGNET, FieldSpec
from mtbsim.model.scenario import Scenario
from mtbsim.model.swimmer import make_consts, make_workspace
from mtbsim.physics.dh import ppr_inverse_kinematics
from mtbsim.simulate.closed_loop import _magnet_pose
from mtbsim.simulate.hydro_cache import hydro_table_for
from mtbsim.simulate.rig import alignment_rate, make_rig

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
                  dimension=A.dimension, magnetization=A.magnetization,
                  background=np.array(scenario.field.background, float))
        for _ in range(2))
    return P, W, A, joints, specs


def _gap_or_none(value: float):
    return float(value) if np.isfinite(value) else None


def setup_rig(scenario: Scenario, P, W, A, joints, y0):
    """Rig constants and state (camera, estimator, guidance) of a closed-loop run.

    The Kalman filter's alignment rate is measured on the compiled swimmer at the
    start, with the magnet at its initial pose.
    """
    k_align = 0.0
    if scenario.sensing.estimator == "kalman":
        spec = setup(scenario)[4][0]
        _magnet_pose(A, joints[:, 0].copy(), np.zeros((4, 4)), spec.centre, spec.R_mag)
        k_align = alignment_rate(scenario, P, W, A, spec, y0, scenario.initial.tail_phase)
    return make_rig(scenario, scenario.simulation.dt, k_align)


def metrics(acc: np.ndarray) -> dict:
    """The paper's metrics from the run's accumulators (SI units in the key names).

    Energies (J): ``electrical_energy_J`` is ``int V I dt`` of the three drives;
    ``dissipated_energy_J`` the resistive loss plus the limits' impact loss;
    ``limit_work_J`` the work the joints did on their moving limits (negative: the
    limits did work on the joints); ``energy_stored_change_J`` the change of the joints'
    kinetic and the windings' magnetic energy. ``energy_balance_error_rel`` is
    ``|in - dissipated - limit work - stored change|`` over the largest of
    ``|in|, |dissipated|, |limit work|`` (docs/model.md).
    """
    n = max(acc[6], 1.0)
    T = acc[19]
    per_joint = lambda a: dict(zip(JOINTS, map(float, a), strict=True))  # noqa: E731
    e_in = float(np.sum(acc[13:16]))
    resistive = float(np.sum(acc[16:19]))
    impact = float(np.sum(acc[23:26]))
    work = float(np.sum(acc[26:29]))
    stored = float(np.sum(acc[32:35]) - np.sum(acc[29:32]))
    dissipated = resistive + impact
    scale = max(abs(e_in), abs(dissipated), abs(work), 1e-300)
    return {
        "simulated_time_s": float(T),
        "position_error_max_m": {"x": float(acc[0]), "y": float(acc[1])},
        "position_error_rms_m": {"x": float(np.sqrt(acc[2] / n)),
                                 "y": float(np.sqrt(acc[3] / n))},
        "heading_error_max_rad": float(acc[4]),
        "heading_error_rms_rad": float(np.sqrt(acc[5] / n)),
        "motor_current_peak_A": per_joint(acc[7:10]),
        "pwm_active_fraction": per_joint(acc[10:13] / T),
        "electrical_energy_J": e_in,
        "electrical_energy_per_joint_J": per_joint(acc[13:16]),
        "dissipated_energy_J": dissipated,
        "resistive_loss_J": resistive,
        "limit_impact_loss_J": impact,
        "limit_work_J": work,
        "energy_stored_change_J": stored,
        "energy_balance_error_rel": abs(e_in - dissipated - work - stored) / scale,
        "min_wall_gap_m": _gap_or_none(acc[35]),
        "max_wall_gap_m": _gap_or_none(acc[36]),
        "final_wall_gap_m": _gap_or_none(acc[37]),
    }
