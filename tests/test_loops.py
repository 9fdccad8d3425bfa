"""Each mode's loop owns the call of its kernel (``simulate/loops.py``), each mode has
its own compiled record (``simulate/system.py``), and a run's random components draw
from one seed, ``System.seed``."""

import dataclasses
import re
from pathlib import Path

import numpy as np

from mtbsim.app.config.loading import load_scenario
from mtbsim.simulate.loops import ClosedLoop, SwimmerLoop, loop_for, seed_key, seeded
from mtbsim.simulate.runs import Run
from mtbsim.simulate.series import CLOSED_LOOP_SERIES, RIG_SERIES, make_buffers
from mtbsim.simulate.system import (
    UNKEYED,
    ClosedLoopSystem,
    SwimmerSystem,
    System,
    compile_system,
    reseeded,
)

SRC = Path(__file__).resolve().parents[1] / "src" / "mtbsim"

KERNEL_CALL = re.compile(
    r"\b(?:closed_loop|closed_loop_averaged|swimmer_run|swimmer_run_averaged)\.advance\(")


def test_no_caller_but_the_loops_calls_a_run_kernel():
    """The closed loop's 17 positional arguments were assembled by hand in four places
    (runs, plant, twice in population)."""
    found = [f"{p.relative_to(SRC)}:{i}" for p in SRC.rglob("*.py")
             if p.name != "loops.py"
             for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
             if KERNEL_CALL.search(line) and not FORWARDED.search(line)]
    assert found == []
    assert KERNEL_CALL.search("rows, _ = closed_loop.advance(S, n, 1, dt")  # it can fail
    assert not FORWARDED.search("rows, _ = closed_loop.advance(S, n, 1, dt")


FORWARDED = re.compile(r"\.advance\(args\[0\], .+, \*args\[1:\]\)")
"""A call that forwards a loop's own arguments (``ClosedLoop.arguments``, less the
target) as they are: ``simulate/plant_batch.py``'s, many plants in one compiled call."""


POPULATION_CALL = re.compile(r"\b(?:run_population|PopulationStepper|closed_loop_joints|"
                             r"centroid_loop)\(")


def test_no_caller_but_the_population_record_assembles_its_run():
    """``app/run/population.py`` compiled the tracked cell's system and assembled
    ``run_population``'s ten positional arguments itself (locally and per shard)."""
    own = {"simulate/population.py", "simulate/population_system.py"}
    found = [f"{p.relative_to(SRC)}:{i}" for p in SRC.rglob("*.py")
             if p.relative_to(SRC).as_posix() not in own
             for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
             if POPULATION_CALL.search(line)]
    assert found == []
    assert POPULATION_CALL.search("tracks = run_population(cells, n_steps")  # it can fail


def _short(name, **overrides):
    return load_scenario(name, **{"simulation.duration": 0.08, **overrides})


MODE_TEST = re.compile(r"\.mode\s*[!=]=\s*[\"']")


def test_each_mode_compiles_to_its_own_record_and_its_loop():
    """``System`` was one record of optional fields, each mode leaving the other's
    unset, and its consumers tested ``system.mode``."""
    closed = compile_system(_short("paper-i"))
    swimmer = compile_system(_short("msr1-wall"))
    assert type(closed) is ClosedLoopSystem and type(swimmer) is SwimmerSystem
    assert isinstance(closed, System) and isinstance(swimmer, System)
    assert (closed.mode, swimmer.mode) == ("closed-loop", "swimmer")
    assert "mode" not in {f.name for f in dataclasses.fields(System)}  # a class value
    assert not hasattr(swimmer, "arm") and not hasattr(closed, "field")
    for cls in (ClosedLoopSystem, SwimmerSystem):
        own = {f.name for f in dataclasses.fields(cls)} - {
            f.name for f in dataclasses.fields(System)}
        assert own and all(f.default is dataclasses.MISSING for f in dataclasses.fields(cls)
                           if f.name in own), cls.__name__  # none optional
    assert type(loop_for(closed)) is ClosedLoop and type(loop_for(swimmer)) is SwimmerLoop
    assert type(reseeded(swimmer, 2)) is SwimmerSystem
    averaged = compile_system(_short("msr1-wall", **{"swimmer.model": "phase-averaged"}))
    assert swimmer.averaged is None and averaged.averaged.steps >= 1
    assert type(dataclasses.replace(averaged, averaged=None)) is SwimmerSystem
    found = [f"{p.relative_to(SRC)}:{i}" for p in (SRC / "simulate").rglob("*.py")
             for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
             if MODE_TEST.search(line) and "scenario.mode" not in line]
    assert found == []  # below app, the record's type tells the modes


def test_the_one_seed_keys_the_noise_and_the_camera():
    system = compile_system(_short("path-square"), seed=11)
    assert system.seed == 11
    assert system.noise.seed == system.rig.C.seed == np.uint64(UNKEYED)  # none their own
    noise, rig = seeded(system)
    assert noise.seed == rig.C.seed == seed_key(11) == np.uint64(11)
    assert seed_key(-1) == np.uint64(2**64 - 1)
    other = reseeded(system, 12)
    changed = [f.name for f in dataclasses.fields(system)
               if getattr(other, f.name) is not getattr(system, f.name)]
    assert changed == ["seed"] and other.seed == 12
    loop = ClosedLoop(other)
    assert loop.noise.seed == loop.rig.C.seed == np.uint64(12)
    assert SwimmerLoop(compile_system(_short("msr1-wall"), seed=5)).noise.seed == 5


def _rows(system):
    run = Run(system)
    chunks = list(run.chunks())
    return {k: np.concatenate([c[k] for c in chunks]) for k in
            ("swimmer_position", "estimated_position")}, run.metrics()


def test_a_reseeded_system_runs_as_one_compiled_with_that_seed():
    scenario = _short("path-square")
    a, ma = _rows(compile_system(scenario, seed=3))
    b, mb = _rows(reseeded(compile_system(scenario), 3))
    c, _ = _rows(compile_system(scenario, seed=4))
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert ma == mb and ma["seed"] == 3
    assert not np.array_equal(a["estimated_position"], c["estimated_position"])  # camera
    assert not np.array_equal(a["swimmer_position"], c["swimmer_position"])  # noise


def test_a_loop_advanced_in_pieces_is_the_loop_advanced_at_once():
    system = compile_system(_short("paper-i", **{"simulation.duration": 0.005}))
    series = CLOSED_LOOP_SERIES + RIG_SERIES
    whole, pieces = ClosedLoop(system), ClosedLoop(system)
    out = make_buffers(series, system.n_steps + 1)
    rows, done = whole.advance(system.n_steps, out)
    assert done and rows == system.n_steps // system.every + 1
    got = []
    for target in (3, 7, system.n_steps):
        part = make_buffers(series, system.n_steps + 1)
        n, _ = pieces.advance(target, part)
        got.append([a[:n] for a in part])
    for i, a in enumerate(out):
        assert np.array_equal(a[:rows], np.concatenate([g[i] for g in got])), series[i].name
    assert whole.metrics() == pieces.metrics()
