"""One cold compilation on two cores: a helper process and per-kernel locks.

numba compiles a run loop and everything below it in one process, one function after
the other. While :func:`mtbsim.app.run.kernels.ensure_compiled` compiles the loop, it
starts a helper process (:func:`start_helper`) that compiles the loop's costliest
callees (:func:`mtbsim.simulate.callees.loop_callees`) from example arguments, the
ones the loop reaches last first, then the kernels of any further mode. Both
processes run under :func:`shared_compilation`: a kernel that one of them is about to
compile is locked (a file per function and signature), so that the other waits for it
and loads it from numba's cache instead of compiling it again. The compiled code is
the same; only who compiles it changes.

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
import subprocess
import sys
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


def start_helper(scenarios: Sequence[Scenario]) -> subprocess.Popen | None:
    """Start the helper process for the cold modes of ``scenarios`` (one scenario per
    mode, in the order the caller compiles them); None where it cannot be started (the
    caller then compiles everything itself)."""
    try:
        payload = pickle.dumps(list(scenarios))
    except Exception:  # whatever pickle raises: no helper, no harm
        return None
    try:
        helper = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  env=os.environ.copy())
    except OSError:
        return None
    try:
        with helper.stdin:
            helper.stdin.write(payload)
    except OSError:  # it ended at once
        stop_helper(helper)
        return None
    return helper


def stop_helper(helper: subprocess.Popen | None) -> None:
    """End the helper: what it still compiles the caller has not needed."""
    if helper is None:
        return
    if helper.poll() is None:
        helper.terminate()
    helper.wait()


def argument_types(args: Sequence) -> tuple:
    """numba's types of example arguments (an argument already a numba type is kept:
    a literal)."""
    import numba

    return tuple(a if isinstance(a, numba.types.Type) else numba.typeof(a) for a in args)


def compile_callees(scenarios: Sequence[Scenario]) -> None:
    """The helper's work: the first mode's costliest callees, then the further modes'
    kernels whole."""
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
    """``python -m mtbsim.app.run.compile_share``: the helper, scenarios pickled on
    stdin (from :func:`start_helper`)."""
    scenarios = pickle.loads(sys.stdin.buffer.read())
    with shared_compilation(Path(os.environ["NUMBA_CACHE_DIR"])):
        compile_callees(scenarios)


if __name__ == "__main__":
    main()
