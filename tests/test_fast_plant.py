"""The fast plant: ``swimmer.model = "phase-averaged"`` for a single cell (swimmer mode
and the closed loop), ``control.pwm_mode = "averaged"``, and the environments'
``cell_model="phase-averaged"``.

References: the population's phase-averaged cell (``simulate.population``, validated
in tests/test_population_averaged.py) for the swimmer-mode loop; the resolved closed
loop for the averaged one (the same heading tracking within 25 %, the paper's
controller no longer chasing the wobble); the continuous PWM for the averaged drive
(the same joint path to a fraction of the ripple, no more energy); the resumed run
for the kernel's resumption.
"""

import numpy as np
import pytest

from mtbsim.app.config.errors import ConfigError
from mtbsim.app.config.loading import load_scenario
from mtbsim.app.run.api import simulate
from mtbsim.simulate.runs import Run
from mtbsim.simulate.system import compile_system

FAST = {"swimmer.model": "phase-averaged"}
SECOND = {"simulation.duration": 1.0}


def _metrics(name, **overrides):
    return simulate(load_scenario(name, **overrides)).metrics


def test_the_averaged_closed_loop_tracks_as_the_resolved_one_with_less_energy():
    resolved = _metrics("paper-i", **SECOND)
    fast = _metrics("paper-i", **SECOND, **FAST)
    rms, rms0 = fast["heading_error_rms_rad"], resolved["heading_error_rms_rad"]
    assert abs(rms - rms0) <= 0.25 * rms0, (rms, rms0)
    yaw, yaw0 = (m["electrical_energy_per_joint_J"]["theta3"] for m in (fast, resolved))
    assert yaw < 0.2 * yaw0  # the wobble at the tail's frequency is not chased
    assert fast["position_error_max_m"]["x"] < 2e-6  # the arm keeps the magnet over it


def test_the_averaged_drive_follows_the_switched_one_without_its_ripple_loss():
    tracks = {}
    for mode in ("continuous", "averaged"):
        run = simulate(load_scenario("paper-i", **SECOND, **{"control.pwm_mode": mode}))
        tracks[mode] = run
    q = {k: r.series()["joint_position_theta3"] for k, r in tracks.items()}
    swing = np.ptp(q["continuous"])
    assert np.max(np.abs(q["averaged"] - q["continuous"])) < 0.05 * swing
    e = {k: r.metrics["electrical_energy_per_joint_J"]["theta3"] for k, r in tracks.items()}
    assert e["averaged"] <= e["continuous"]


def test_a_resumed_averaged_loop_is_the_same_loop():
    """Chunks of 7 rows (the kernel stops and resumes mid-run) give the rows of one
    chunk, bit for bit."""
    system = compile_system(load_scenario("paper-i", **FAST, **{"simulation.duration": 0.1,
                                                                "noise.thermal": True}))
    one = [c for c in Run(system, chunk_rows=1000).chunks()]
    many = [c for c in Run(system, chunk_rows=7).chunks()]
    assert len(many) > 10
    for key in one[0]:
        np.testing.assert_array_equal(one[0][key], np.concatenate([c[key] for c in many]))


def test_swimmer_mode_averaged_is_the_populations_averaged_cell():
    """A single cell in a field with swimmer.model = "phase-averaged" swims as a
    population of that one cell (whose model follows swimmer.model)."""
    from mtbsim.app.run.population import simulate_population

    keys = {"simulation.duration": 0.2, **FAST}
    single = simulate(load_scenario("msr1-bulk", **keys))
    pop = simulate_population(load_scenario("msr1-bulk", **keys,
                                            population={"size": 1, "seed": 0}))
    np.testing.assert_allclose(pop.position[0], single.series()["swimmer_position"],
                               rtol=0, atol=1e-15)
    resolved = simulate(load_scenario("msr1-bulk", **{"simulation.duration": 0.2}))
    drift = (single.metrics["mean_axial_speed_m_s"], resolved.metrics["mean_axial_speed_m_s"])
    assert drift[0] == pytest.approx(drift[1], rel=0.05)  # the same swimming speed


def test_the_phase_averaged_cell_needs_the_calibrated_table():
    with pytest.raises(ConfigError, match=r'^swimmer\.model: "phase-averaged" needs '
                                          r'hydro\.model = "calibrated" \(now "rft"\)'):
        load_scenario("paper-i", **FAST, **{"hydro.model": "rft"})


def test_the_resolved_model_stays_the_default():
    scenario = load_scenario("paper-i")
    assert scenario.swimmer.model == "resolved" and scenario.control.pwm_mode == "continuous"
    assert compile_system(scenario).averaged is None
    system = compile_system(load_scenario("paper-i", **FAST))
    assert system.averaged.steps == 4  # 1 ms of 250 us steps, dividing the 1 ms rows


def test_the_fast_environment_is_seeded_and_its_vector_env_matches_it():
    gym = pytest.importorskip("gymnasium")
    import mtbsim.gym  # noqa: F401
    from mtbsim.gym import FAST_PLANT, SteerEnv
    from mtbsim.gym_vector import SteerVectorEnv

    short = {"simulation.duration": 0.05}
    env = SteerEnv(overrides=short, cell_model="phase-averaged")
    for key, value in FAST_PLANT.items():
        section, name = key.split(".")
        assert getattr(getattr(env.scenario, section), name) == value
    assert env.scenario.control.sample_time == env.scenario.simulation.dt

    def rollout(e, seed):
        out = [e.reset(seed=seed)[0]]
        for i in range(5):
            out.append(e.step(np.float32([np.sin(i)]))[0])
        return np.array(out)

    a, b, c = rollout(env, 3), rollout(env, 3), rollout(env, 4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    vec = SteerVectorEnv(2, overrides=short, cell_model="phase-averaged")
    obs, _ = vec.reset(seed=3)
    np.testing.assert_array_equal(obs[0], a[0])
    for i in range(5):
        obs, *_ = vec.step(np.float32([[np.sin(i)], [0.0]]))
        np.testing.assert_array_equal(obs[0], a[i + 1])
    with pytest.raises(ValueError, match="cell_model 'fast'"):
        gym.make("mtbsim/Steer-v0", cell_model="fast")


def test_the_camera_samples_inside_the_averaged_steps():
    """PathFollow-v0 (a 30 fps camera with a Kalman filter) on the fast plant: the
    camera still samples at every simulation.dt, so the estimate is as good as on
    the resolved plant (2 s of a zero-action episode)."""
    pytest.importorskip("gymnasium")
    from mtbsim.gym import PathFollowEnv

    metrics = {}
    for model in ("resolved", "phase-averaged"):
        env = PathFollowEnv(cell_model=model, overrides={"simulation.duration": 2.0})
        env.reset(seed=0)
        while True:
            *_, terminated, truncated, _ = env.step(np.float32([0.0]))
            if terminated or truncated:
                break
        metrics[model] = env.plant.metrics()
    fast, resolved = metrics["phase-averaged"], metrics["resolved"]
    assert fast["status"] == "ok"
    for axis in ("x", "y"):
        assert fast["estimation_error_rms_m"][axis] == pytest.approx(
            resolved["estimation_error_rms_m"][axis], rel=0.3)
    assert fast["cross_track_error_rms_m"] == pytest.approx(
        resolved["cross_track_error_rms_m"], rel=0.25)
    assert 0 < fast["heading_estimation_error_rms_rad"] < 2 * \
        resolved["heading_estimation_error_rms_rad"]


@pytest.mark.parametrize("seed", range(3))
def test_the_averaged_closed_loop_has_the_drive_as_built(seed):
    """The phase-averaged closed loop (its own kernel) has the resolved one's amplifier
    limit, winding model and lead clamp: at random rigs, gains and a low peak limit that
    binds, no current passes the limit, the energy balance closes, the windings heat,
    and the command-limited lead is counted (the merge of the drive into this kernel)."""
    rng = np.random.default_rng(seed)
    gains = np.array(load_scenario("paper-i").control.gains.as_tuple())
    peak = float(rng.uniform(0.5, 4.0))
    o = {**FAST, "simulation.duration": 0.2,
         "arm.magnet_height": float(rng.uniform(0.015, 0.1)),
         "arm.amplifier.peak_current": peak,
         "arm.amplifier.continuous_current": peak * float(rng.uniform(0.1, 1.0)),
         "control.pwm_mode": str(rng.choice(["continuous", "averaged"])),
         "control.gains": list(gains * 10 ** rng.uniform(0, 2)),
         "control.reference.kind": "step", "control.reference.value": float(rng.uniform(1, 3))}
    r = simulate(load_scenario("paper-i", **o))
    m = r.metrics
    assert max(m["motor_current_peak_A"].values()) <= peak * (1 + 1e-12)
    assert np.max(np.abs(r.dataset.motor_current.values)) <= peak * (1 + 1e-12)
    assert m["energy_balance_error_rel"] <= 1e-9
    assert m["current_limited_time_s"]["theta3"] > 0.0  # the limit bound
    ambient = r.scenario.arm.motor.thermal.ambient_temperature
    assert m["winding_temperature_peak_K"]["theta3"] > ambient  # the winding heats
    assert m["lead_limited_time_s"] > 0.0  # a step of 1-3 rad: the clamp binds


@pytest.mark.parametrize("keys", [FAST, {**FAST, "control.pwm_mode": "averaged"}],
                         ids=["phase-averaged cell", "and averaged PWM"])
def test_the_fast_paper_i_tracks_within_a_quarter_of_the_resolved_rms(keys):
    """``paper-i`` (4 s, the benchmark's run) on the fast plant: the heading error rms
    within 25 % of the resolved run's."""
    resolved = _metrics("paper-i")
    fast = _metrics("paper-i", **keys)
    rms, rms0 = fast["heading_error_rms_rad"], resolved["heading_error_rms_rad"]
    assert abs(rms - rms0) <= 0.25 * rms0, (rms, rms0)


def _kept_copies(kernel, seen=None):
    """The kernels that a tree of ``physics.jit.without_refcounts`` keeps counting."""
    from numba.core.registry import CPUDispatcher

    from mtbsim.physics.jit import COUNTED_COPY

    seen = set() if seen is None else seen
    kept = []
    for value in kernel.py_func.__globals__.values():
        if isinstance(value, CPUDispatcher) and id(value) not in seen:
            seen.add(id(value))
            if value.py_func.__qualname__.endswith(COUNTED_COPY):
                kept.append(value)
            elif value.targetoptions.get("_nrt") is False:
                kept += _kept_copies(value, seen)
    return kept


def test_the_loop_without_reference_counting_is_the_counted_loop_bit_for_bit():
    """``closed_loop_averaged.advance`` (compiled without numba's reference counting)
    against ``advance_counted`` (the same function, counted) on path-square (thermal
    noise, a 30 fps camera and a Kalman filter, a path's guidance), every output row;
    the kernels the copy keeps counting return no array (which nothing would free)."""
    import ast
    import inspect
    import textwrap

    from mtbsim.simulate import closed_loop_averaged as cla
    from mtbsim.simulate.loops import ClosedLoop
    from mtbsim.simulate.series import CLOSED_LOOP_SERIES, RIG_SERIES, make_buffers

    system = compile_system(load_scenario("path-square", **FAST,
                                          **{"simulation.duration": 0.3}))
    results = []
    for kernel in (cla.advance, cla.advance_counted):
        loop = ClosedLoop(system)
        assert loop.averaged
        state = loop.state
        out = make_buffers(CLOSED_LOOP_SERIES + RIG_SERIES, system.n_steps + 2)
        rows, done = kernel(*loop.arguments(system.n_steps, out))
        assert done
        results.append((rows, out, state))
    (rows, out0, s0), (rows1, out1, s1) = results
    assert rows == rows1 > 50
    for a, b in zip(out0, out1, strict=True):
        np.testing.assert_array_equal(a[:rows], b[:rows])
    np.testing.assert_array_equal(s0.acc, s1.acc)
    kept = _kept_copies(cla.advance)
    assert {k.py_func.__name__ for k in kept} == {"_project_positive_semidefinite",
                                                  "_image_frame"}
    for k in kept:  # in place: no value returned at all
        tree = ast.parse(textwrap.dedent(inspect.getsource(k.py_func)))
        assert not [r for r in ast.walk(tree) if isinstance(r, ast.Return) and r.value], k


def test_a_reset_keeps_the_cells_phase_averaged_table_and_hashes_nothing(monkeypatch):
    """An environment's reset compiled its scenario again and hashed the cell's whole
    table (~2 ms of a ~4 ms reset) to find its phase-averaged table, since each plant of
    a vector env holds its own arrays; the plant now keeps the table with its cell."""
    import hashlib

    from mtbsim.app.run.plant import Plant

    scenario = load_scenario("paper-i", **{"simulation.duration": 0.02, **FAST})
    plant = Plant(scenario)
    hydro = plant.system.averaged.hydro
    Plant(scenario)  # a second plant (a vector env's next one): arrays of its own
    calls = []
    real = hashlib.blake2b
    monkeypatch.setattr(hashlib, "blake2b", lambda *a, **k: calls.append(1) or real(*a, **k))
    plant.scenario = scenario.with_overrides(**{"initial.yaw": 0.4})
    assert plant.system.averaged.hydro is hydro and calls == []
    fresh = Plant(scenario.with_overrides(**{"initial.yaw": 0.4}))
    np.testing.assert_array_equal(plant.system.averaged.hydro.table,
                                  fresh.system.averaged.hydro.table)
    calls.clear()
    plant.scenario = scenario.with_overrides(**{"swimmer.tail_rate": 600.0})  # a new cell
    assert calls  # its table looked up again, not taken from the last cell
