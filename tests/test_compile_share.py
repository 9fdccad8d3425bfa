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
        wrapped = step.rk4_finish._cache
        assert isinstance(wrapped, compile_share._SharedCache)
        wrapped._held["key"] = open(tmp_path / "key", "a")
    assert not isinstance(step.rk4_finish._cache, compile_share._SharedCache)
    assert not wrapped._held


def test_what_cannot_be_sent_to_the_helper_starts_no_helper():
    import threading

    assert compile_share.start_helper([threading.Lock()]) is None  # not picklable
    compile_share.stop_helper(None)


PLAN = '''
import json, sys, mtbsim
from mtbsim.app.run import kernels
from mtbsim.app.run.compile_share import argument_types
from mtbsim.model.field import make_field_spec
from mtbsim.simulate.callees import loop_callees
from mtbsim.simulate.system import swimmer_consts
scenario = mtbsim.load_scenario(sys.argv[1])
kernels.ensure_compiled([scenario], quiet=True)
calls = loop_callees(scenario.mode, swimmer_consts(scenario),
                     make_field_spec(scenario.field))
print(json.dumps({kernel.__name__: [[str(a) for a in sig] for sig in kernel.signatures]
                  + [[str(a) for a in argument_types(args)]] for kernel, args in calls}))
'''


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["paper-i", "msr1-wall"])
def test_the_loops_call_the_helpers_kernels_with_the_helpers_types(tmp_path, preset):
    """A cold compilation with the helper: each kernel of its plan is loaded by the run
    loop with the plan's signature, and with no other (a call site that passes other
    types would compile it twice, one of them for nothing)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", PLAN, preset], env=env, check=True,
                         capture_output=True, text=True, timeout=1200).stdout
    for name, (*used, planned) in json.loads(out).items():
        assert used == [planned], name
    marker = json.loads(next(tmp_path.glob("mtbsim-*.ready")).read_text())
    assert marker["compilations"] > 20  # this process compiled the rest
