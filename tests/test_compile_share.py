"""A cold compilation shared by two processes: the per-kernel locks and the helper's
plan (issue 17)."""

import json
import os
import subprocess
import sys
import time

import pytest

from mtbsim.app.run import compile_share

HOLDER = '''
import sys, time
from pathlib import Path
from mtbsim.app.run.compile_share import _SharedCache
sys.path.insert(0, sys.argv[2])
from store import Store
cache = _SharedCache(Store(sys.argv[1]), "kernel", Path(sys.argv[1]))
assert cache.load_overload("(float64,)", None) is None  # a miss: this process compiles
print("compiling", flush=True)
time.sleep(1.5)
cache.save_overload("(float64,)", "compiled by the holder")
'''

STORE = '''
from pathlib import Path
class Store:
    """numba's cache stand-in: a file per signature."""
    def __init__(self, folder):
        self.folder = Path(folder)
    def load_overload(self, sig, target_context):
        path = self.folder / ("entry" + sig)
        return path.read_text() if path.exists() else None
    def save_overload(self, sig, data):
        (self.folder / ("entry" + sig)).write_text(data)
'''


def test_a_kernel_being_compiled_elsewhere_is_waited_for_then_loaded(tmp_path):
    (tmp_path / "store.py").write_text(STORE)
    sys.path.insert(0, str(tmp_path))
    try:
        from store import Store
    finally:
        sys.path.remove(str(tmp_path))
    folder = tmp_path / "cache"
    folder.mkdir()
    cache = compile_share._SharedCache(Store(folder), "kernel", folder)
    with subprocess.Popen([sys.executable, "-c", HOLDER, str(folder), str(tmp_path)],
                          stdout=subprocess.PIPE, text=True) as holder:
        assert holder.stdout.readline().strip() == "compiling"
        start = time.perf_counter()
        loaded = cache.load_overload("(float64,)", None)
        waited = time.perf_counter() - start
    assert holder.returncode == 0
    assert loaded == "compiled by the holder" and waited > 0.5  # not compiled twice
    assert cache.load_overload("(int64,)", None) is None  # another signature: ours
    assert cache._held and cache.load_overload("(int64,)", None) is None  # no self-wait
    cache.save_overload("(int64,)", "ours")
    assert not cache._held and cache.load_overload("(int64,)", None) == "ours"


def test_a_lock_left_by_a_failed_compilation_is_dropped_with_the_block(tmp_path):
    from mtbsim.simulate import swimmer_step as step

    with compile_share.shared_compilation(tmp_path):
        wrapped = step.rk4_stages._cache
        assert isinstance(wrapped, compile_share._SharedCache)
        wrapped._held["key"] = open(tmp_path / "key", "a")
    assert not isinstance(step.rk4_stages._cache, compile_share._SharedCache)
    assert not wrapped._held


HELPER = '''
import os, sys, threading, time
from mtbsim.app.run import compile_share
def work(scenarios):  # the helper's work, here: say it ran, then never end
    print("from the helper", flush=True)
    os.write(int(sys.argv[1]), str(len(scenarios)).encode())
    time.sleep(600)
compile_share.compile_callees = work
read, write = os.pipe()
sys.argv.append(str(write))
helper = compile_share.start_helper(["a", "b"])
print("ran", os.read(read, 10).decode(), flush=True)
compile_share.stop_helper(helper)  # ends it: no wait for the sleep
try:
    os.waitpid(helper, 0)
except ChildProcessError:
    print("reaped")
stop = threading.Event()
other = threading.Thread(target=stop.wait)
other.start()
spawned = compile_share.start_helper(["a"])  # a new interpreter, not a fork
print("beside a thread", type(spawned).__name__, compile_share.start_helper([threading.Lock()]))
compile_share.stop_helper(spawned)
print("ended", spawned.returncode is not None)
stop.set()
'''


def test_the_helper_is_forked_silent_and_ended_but_spawned_beside_a_thread():
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", HELPER], capture_output=True, text=True,
                         timeout=60, check=True).stdout.split("\n")
    assert out[:4] == ["ran 2", "reaped", "beside a thread Popen None", "ended True"]
    assert time.perf_counter() - start < 30  # the sleeping helper was ended


PLAN = '''
import json, sys, mtbsim
from mtbsim.app.run import compile_share, kernels
from mtbsim.model.field import make_field_spec
from mtbsim.simulate.callees import control_callees, loop_callees
from mtbsim.simulate.system import compile_system, swimmer_consts
scenario = mtbsim.load_scenario(sys.argv[1])
if sys.argv[2] == "spawn":  # a thread: the helper is a new interpreter, not a fork
    import threading
    threading.Thread(target=threading.Event().wait, daemon=True).start()
kernels.ensure_compiled([scenario], quiet=True)
calls = loop_callees(scenario.mode, swimmer_consts(scenario),
                     make_field_spec(scenario.field))
if scenario.mode == "closed-loop":
    calls += control_callees(compile_system(scenario))
name = lambda kernel: kernel.py_func.__module__ + "." + kernel.py_func.__qualname__
print(json.dumps({
    "planned": [[name(k), [str(a) for a in compile_share.argument_types(args)]]
                for k, args in calls],
    "compiled": {name(k): [[str(a) for a in sig] for sig in k.signatures]
                 for k in compile_share._kernels() if k.signatures},
    "loaded": sum(bool(k.stats.cache_hits) for k in compile_share._kernels())}))
'''


@pytest.mark.slow
@pytest.mark.parametrize(("preset", "helper"), [("paper-i", "fork"), ("msr1-wall", "fork"),
                                                ("paper-i", "spawn")])
def test_a_cold_compilation_compiles_each_kernel_once_with_the_plans_types(tmp_path,
                                                                          preset, helper):
    """A cold compilation on two processes: every kernel of the compiling process holds
    one signature (no kernel compiled twice, for a constant or for a plan's example of
    other types than the loop's), and each call of the two plans has the types that the
    loop compiled the kernel for."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = json.loads(subprocess.run([sys.executable, "-c", PLAN, preset, helper], env=env,
                                    check=True, capture_output=True, text=True,
                                    timeout=1200).stdout)
    compiled = out["compiled"]
    assert len(compiled) > 20
    assert {k: s for k, s in compiled.items() if len(s) > 1} == {}
    for name, types in out["planned"]:
        assert compiled.get(name) == [types], name
    # the helper's compilations were loaded (0 without a helper); how many depends on the
    # machine's speed: 9 on a loaded CI machine, 10-20 here
    assert out["loaded"] > 0
    marker = json.loads(next(tmp_path.glob("mtbsim-*.ready")).read_text())
    assert marker["compilations"] > 0  # this process compiled the loop
