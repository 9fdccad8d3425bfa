"""One cold compilation on two cores: a helper process and per-kernel locks.

numba compiles a run loop and everything below it in one process, one function after
the other. While :func:`mtbsim.app.run.kernels.ensure_compiled` compiles the loop, it
forks a helper process (:func:`start_helper`) and the two share the work, each from
example arguments of the loop's types (:mod:`mtbsim.simulate.callees`): the helper
compiles the swimmer's evaluation and the thermal increment, then the kernels of any
further mode; the compiling process builds the system (which compiles the arm's
kernels) and compiles the closed loop's other callees (:func:`compile_control_part`),
then the loop itself, from what the two left in numba's cache. Both processes run
under :func:`shared_compilation`: a kernel that one of them is about to compile is
locked (a file per function and signature), so that the other waits for it and loads
it from numba's cache instead of compiling it again. The compiled code is the same;
only who compiles it changes.

The locks are held on numba's per-function cache (``Dispatcher._cache``: its
``load_overload`` and ``save_overload``), wrapped for the block and restored after it.
Where numba's internals differ from those this was written for, nothing is wrapped and
the compilation runs in one process, as before.
"""

import contextlib
import fcntl
import hashlib
import os
import pickle
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path

from mtbsim.model.scenario import Scenario

LOCK_FOLDER = "kernel-locks"
"""Sub-folder of the kernel cache holding one lock file per kernel and signature."""


class _SharedCache:
    """numba's cache of one compiled function, with a lock around each compilation."""

    def __init__(self, inner, name: str, folder: Path):
        self._inner, self._name, self._folder = inner, name, folder
        self._held = {}

    def __getattr__(self, attr):
        return getattr(self._inner, attr)

    def _key(self, sig) -> str:
        return hashlib.sha1(f"{self._name}:{sig}".encode()).hexdigest()

    def load_overload(self, sig, target_context):
        """The cached compilation of ``sig``; on a miss, wait for the other process's
        compilation of it, or take its lock (then None: the caller compiles it)."""
        cres = self._inner.load_overload(sig, target_context)
        key = self._key(sig)
        if cres is not None or key in self._held:
            return cres
        handle = open(self._folder / key, "a")
        fcntl.flock(handle, fcntl.LOCK_EX)  # waits while the other process compiles it
        cres = self._inner.load_overload(sig, target_context)
        if cres is not None:
            handle.close()
            return cres
        self._held[key] = handle
        return None

    def save_overload(self, sig, data):
        """Save the compilation, then let the other process load it."""
        try:
            self._inner.save_overload(sig, data)
        finally:
            handle = self._held.pop(self._key(sig), None)
            if handle is not None:
                handle.close()

    def release(self) -> None:
        """Drop every lock still held (a compilation that failed)."""
        for handle in self._held.values():
            handle.close()
        self._held.clear()


def _kernels() -> list:
    """Every compiled function (numba dispatcher) of mtbsim's loaded modules."""
    from numba.core.dispatcher import Dispatcher

    from mtbsim.simulate import callees, runs  # noqa: F401  (the loops, their callees)

    found = {}
    for name, module in list(sys.modules.items()):
        if name.startswith("mtbsim.") and module is not None:
            for value in vars(module).values():
                if isinstance(value, Dispatcher):
                    found[id(value)] = value
    return list(found.values())


@contextlib.contextmanager
def shared_compilation(cache_folder: Path) -> Iterator[None]:
    """Per-kernel compile locks in ``cache_folder`` for the block (see the module)."""
    folder = cache_folder / LOCK_FOLDER
    try:
        from numba.core.caching import Cache

        folder.mkdir(exist_ok=True)
    except (ImportError, OSError):  # another numba, a read-only cache: nothing shared
        yield
        return
    wrapped = []
    for kernel in _kernels():
        cache = getattr(kernel, "_cache", None)
        if isinstance(cache, Cache):
            name = f"{kernel.py_func.__module__}.{kernel.py_func.__qualname__}"
            kernel._cache = _SharedCache(cache, name, folder)
            wrapped.append(kernel)
    try:
        yield
    finally:
        for kernel in wrapped:
            kernel._cache.release()
            kernel._cache = kernel._cache._inner


Helper = int | subprocess.Popen
"""A helper process: the process id of a fork, or a new interpreter."""


def start_helper(scenarios: Sequence[Scenario]) -> Helper | None:
    """Start the helper process for the cold modes of ``scenarios`` (one scenario per
    mode, in the order the caller compiles them); None where it is not started (the
    caller then compiles everything itself).

    A fork where it is safe: the helper starts at once with numba and mtbsim imported,
    inside the caller's :func:`shared_compilation`. Where the caller runs other threads
    (a notebook's kernel, a Dask cluster in the process: a thread that holds a lock at
    the fork would hold it for ever in the helper), a new interpreter instead
    (:func:`_spawn`), ~1.5 s later to start.
    """
    if not hasattr(os, "fork") or threading.active_count() > 1:
        return _spawn(scenarios)
    from numba.core.compiler_lock import global_compiler_lock

    with global_compiler_lock:  # no compilation of this process is under way
        pid = os.fork()
    if pid:
        return pid
    status = 1
    try:  # the helper: silent (the caller reports), and it never returns
        quiet = os.open(os.devnull, os.O_WRONLY)
        os.dup2(quiet, 1)
        os.dup2(quiet, 2)
        compile_callees(scenarios)
        status = 0
    finally:
        os._exit(status)


def _spawn(scenarios: Sequence[Scenario]) -> subprocess.Popen | None:
    """The helper in a new interpreter (:func:`main`), the scenarios pickled on its
    stdin; None where they cannot be pickled or it cannot start."""
    try:
        payload = pickle.dumps(list(scenarios))
    except Exception:  # whatever pickle raises: no helper, no harm
        return None
    try:
        helper = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        return None
    try:
        with helper.stdin:
            helper.stdin.write(payload)
    except OSError:  # it ended at once
        stop_helper(helper)
        return None
    return helper


def stop_helper(helper: Helper | None) -> None:
    """End the helper: what it still compiles the caller has not needed. (numba writes
    each cache entry whole, and a lock dies with its process.)"""
    if helper is None:
        return
    if isinstance(helper, subprocess.Popen):
        helper.kill()
        helper.wait()
        return
    with contextlib.suppress(ProcessLookupError):
        os.kill(helper, signal.SIGKILL)
    os.waitpid(helper, 0)


def argument_types(args: Sequence) -> tuple:
    """numba's types of example arguments."""
    import numba

    return tuple(numba.typeof(a) for a in args)


def compile_control_part(scenario: Scenario) -> None:
    """The compiling process's part before a closed loop: building the system compiles
    the arm's kernels, then the loop's callees besides the swimmer are compiled
    (:func:`mtbsim.simulate.callees.control_callees`) while the helper compiles the
    swimmer's."""
    from mtbsim.app.run.metrics import _first_steps
    from mtbsim.simulate.callees import control_callees
    from mtbsim.simulate.system import compile_system

    if scenario.mode == "closed-loop":
        for kernel, args in control_callees(compile_system(_first_steps(scenario))):
            kernel.compile(argument_types(args))


def compile_callees(scenarios: Sequence[Scenario]) -> None:
    """The helper's work: the first mode's swimmer part
    (:func:`mtbsim.simulate.callees.loop_callees`), then the further modes' kernels
    whole."""
    from mtbsim.app.run.metrics import _first_steps, _metrics_only
    from mtbsim.model.field import make_field_spec
    from mtbsim.simulate.callees import loop_callees
    from mtbsim.simulate.system import swimmer_consts

    first, *further = scenarios
    P = swimmer_consts(first)
    for kernel, args in loop_callees(first.mode, P, make_field_spec(first.field)):
        kernel.compile(argument_types(args))
    for scenario in further:
        _metrics_only(_first_steps(scenario))


def main() -> None:
    """``python -m mtbsim.app.run.compile_share``: the helper in a new interpreter,
    scenarios pickled on stdin (from :func:`start_helper`)."""
    scenarios = pickle.loads(sys.stdin.buffer.read())
    with shared_compilation(Path(os.environ["NUMBA_CACHE_DIR"])):
        compile_callees(scenarios)


if __name__ == "__main__":
    main()
