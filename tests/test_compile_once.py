"""The kernels are compiled once per machine, and the compilation says so (issue 17)."""

import io
import json
import os
import subprocess
import sys
import time

import pytest

import mtbsim
from mtbsim.app.run import kernels

COUNT = '''
import sys, time
from numba.core import event
import mtbsim
from mtbsim.app.run.kernels import ensure_compiled
compiled = []
class Count(event.Listener):
    def on_start(self, ev): pass
    def on_end(self, ev): compiled.append(1)
event.register("numba:compile", Count())
start = time.perf_counter()
ensure_compiled([mtbsim.load_scenario("msr1-wall")], quiet=True)
print(len(compiled), time.perf_counter() - start)
'''


def test_without_a_terminal_the_compilation_prints_whole_lines():
    stream = io.StringIO()  # a file: lines, never a bar
    progress = kernels.CompileProgress(["closed-loop"], stream=stream)
    assert stream.getvalue() == ""  # nothing before a compilation starts
    for _ in range(kernels.COMPILATIONS["closed-loop"] + 5):
        progress.started()
        progress.compiled()
    progress.close()
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("mtbsim: compiling the kernels (once per machine, about "
                               f"{kernels.COMPILE_SECONDS['closed-loop']} s")
    assert [line.split(":")[2].split("%")[0].strip() for line in lines[1:4]] == \
        ["25", "50", "75"]
    assert lines[4].startswith("mtbsim: kernels compiled in")
    assert len(lines) == 5 and "\r" not in stream.getvalue()
    quiet = io.StringIO()
    progress = kernels.CompileProgress(["swimmer"], quiet=True, stream=quiet)
    progress.started()
    progress.compiled()
    progress.close()
    assert quiet.getvalue() == ""


def test_a_second_process_waits_for_the_compile_lock(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    code = ("import time; from mtbsim.app.run.kernels import compile_lock\n"
            "with compile_lock():\n    print('held', flush=True); time.sleep(1.5)")
    with subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                          text=True) as holder:
        assert holder.stdout.readline().strip() == "held"
        start = time.perf_counter()
        with kernels.compile_lock():
            waited = time.perf_counter() - start
    assert waited > 0.5


def test_the_provenance_holds_the_compile_time_apart_from_the_wall_time():
    sc = mtbsim.load_scenario("msr1-wall", **{"simulation.duration": "5 ms"})
    first = mtbsim.simulate(sc)
    assert first.provenance["compile_s"] >= 0.0
    again = mtbsim.simulate(sc)  # loaded in this process: nothing to do
    assert again.provenance["compile_s"] == 0.0
    given = mtbsim.app.run.api.simulate(sc, compile_s=12.5)
    assert given.provenance["compile_s"] == 12.5
    assert 0 < given.provenance["wall_time_s"] < 12.5


@pytest.mark.slow
def test_two_processes_on_an_empty_cache_compile_once(tmp_path):
    """Before issue 17 each process compiled every kernel (two parallel runs: twice)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    with (subprocess.Popen([sys.executable, "-c", COUNT], env=env, stdout=subprocess.PIPE,
                           text=True) as a,
          subprocess.Popen([sys.executable, "-c", COUNT], env=env, stdout=subprocess.PIPE,
                           text=True) as b):
        counts = sorted(int(p.communicate(timeout=1200)[0].split()[0]) for p in (a, b))
    assert counts[0] == 0 and counts[1] > 0  # the loop (its helper compiles the rest)
    marker = json.loads(next(tmp_path.glob("mtbsim-*-swimmer-*.ready")).read_text())
    assert marker["compilations"] == counts[1]


def test_the_collector_thresholds_are_raised_for_the_kernels_and_restored():
    import gc

    before = gc.get_threshold()
    with pytest.raises(RuntimeError), kernels._fewer_collections():
        assert gc.get_threshold() == kernels.GC_THRESHOLD
        raise RuntimeError
    assert gc.get_threshold() == before
    kernels.ensure_compiled([mtbsim.load_scenario("paper-i")], quiet=True)
    assert gc.get_threshold() == before
