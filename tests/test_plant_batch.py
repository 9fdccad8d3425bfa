"""Plants stepped in one compiled call (simulate.plant_batch) are the plants stepped one
by one: the same arrays after every period, bit for bit, for either cell model, a time
or a path reference, and any split of the batch between threads."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from mtbsim.app.run.plant import Plant
from mtbsim.control.commands import CommandError
from mtbsim.simulate.plant_batch import (
    R_DONE,
    R_ENERGY,
    R_MAGNET_X,
    R_POSE_YAW,
    R_REFERENCE,
    R_TIME,
    R_YAW_CURRENT,
    PlantBatch,
)

MAGNET = {"control.command": "magnet", "simulation.duration": 0.05}
FAST = {"swimmer.model": "phase-averaged", "control.pwm_mode": "averaged",
        "control.sample_time": 2.5e-4}


def _plant(scenario="paper-i", seed=3, **extra):
    plant = Plant(scenario, **MAGNET, **extra)
    plant.reset(seed=seed)
    return plant


def _arrays(plant):
    out = [plant.loop, plant.rig_state]
    flat = []
    while out:
        a = out.pop()
        if isinstance(a, np.ndarray):
            flat.append(a)
        elif isinstance(a, tuple):
            out.extend(a)
    return flat


@pytest.mark.parametrize("scenario, extra", [
    ("paper-i", {}), ("paper-i", FAST), ("path-square", FAST)],
    ids=["resolved", "phase-averaged", "path"])
def test_a_batched_period_is_the_plants_own_period_bit_for_bit(scenario, extra):
    rng = np.random.default_rng(4)
    one, two = _plant(scenario, **extra), _plant(scenario, **extra)
    batch = PlantBatch([two])
    which = np.zeros(1, np.int64)
    while not one.done:
        delta = rng.uniform(-1.5, 1.5)
        pose = one.rig_state.pose
        energy = one.advance_period(np.array([pose[0], pose[1], pose[2] + delta]))
        batch.step(which, np.array([delta]))
        batch.count_period(which)
        row = batch.rows[0]
        assert row[R_REFERENCE] == one.reference()  # one evaluation each: the guidance
        assert row[R_ENERGY] == energy and row[R_TIME] == one.time
        assert row[R_POSE_YAW] == one.rig_state.pose[2]
        assert row[R_MAGNET_X] == one.spec.centre[0]
        assert row[R_YAW_CURRENT] == one.loop.joints[2, 2]
        for a, b in zip(_arrays(one), _arrays(two), strict=True):
            np.testing.assert_array_equal(a, b)
    assert batch.rows[0, R_DONE] == 1.0 and one.periods == two.periods > 0


def test_a_batch_split_between_threads_is_the_batch_stepped_at_once():
    noisy = {**FAST, "noise.thermal": True}
    plants = [[_plant(seed=s, **noisy) for s in range(4)] for _ in range(2)]
    alone, split = PlantBatch(plants[0]), PlantBatch(plants[1])
    delta = np.array([0.3, -0.2, 0.9, -1.1])
    every = np.arange(4)
    with ThreadPoolExecutor(1) as pool:
        for _ in range(3):
            alone.step(every, delta)
            helper = pool.submit(split.step, every[2:], delta)
            split.step(every[:2], delta)
            helper.result()
    np.testing.assert_array_equal(alone.rows, split.rows)
    assert len({float(r[R_POSE_YAW]) for r in alone.rows}) == 4  # the plants differ


def test_a_done_plant_and_a_command_that_is_not_finite_are_refused():
    plant = _plant(**FAST)
    batch = PlantBatch([plant])
    which = np.zeros(1, np.int64)
    command = plant.loop.command.copy()
    step = int(plant.loop.step[0])
    batch.step(which, np.array([np.inf]))
    with pytest.raises(CommandError, match="command must be finite"):
        batch.count_period(which)
    np.testing.assert_array_equal(plant.loop.command, command)  # nothing written
    assert int(plant.loop.step[0]) == step
    while not plant.done:
        batch.step(which, np.zeros(1))
        batch.count_period(which)
    batch.step(which, np.zeros(1))
    with pytest.raises(RuntimeError, match="the run is complete"):
        batch.count_period(which)


def test_a_batch_refuses_plants_it_cannot_step():
    drive = Plant("paper-i", **{**MAGNET, "control.command": "drive"})
    drive.reset()
    with pytest.raises(ValueError, match="'magnet' command level"):
        PlantBatch([drive])
    with pytest.raises(ValueError, match="one cell model"):
        PlantBatch([_plant(), _plant(**FAST)])
