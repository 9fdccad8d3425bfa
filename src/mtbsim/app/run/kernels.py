"""The compiled kernels, compiled once per machine: a lock, a marker, a notice.

numba compiles a kernel into its on-disk cache the first time a process needs it, and
every process that starts before the cache holds it compiles it again. Here the first
process to need a mode's kernels takes an exclusive lock (``fcntl.flock``) on a file
in the cache folder, compiles them by running a one-step simulation of the mode and
writes a marker; any other process (a parallel run, a study's worker, a test) that
needs them meanwhile waits on the lock and then loads what the first one compiled. A
process that finds the marker takes no lock. The parent of forked workers calls
:func:`ensure_compiled` before forking, so the workers inherit the loaded kernels.

The compiling process uses the machine's second core: a helper process compiles the
loop's costliest callees meanwhile, and the kernels of any further mode
(:mod:`mtbsim.app.run.compile_share`). While it compiles, the process says so on
stderr: one line when the first kernel compilation starts, then a bar on a terminal or
a line at each quarter of the work when stderr is a file, and one line at the end.
"""

import contextlib
import gc
import json
import os
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import TextIO

from mtbsim import __version__
from mtbsim.app.run import compile_share
from mtbsim.model.scenario import Scenario

COMPILE_SECONDS = {"closed-loop": 20, "swimmer": 15}
"""Time to compile the kernels of one mode alone into an empty cache on the idle
2-core development machine, with the helper process on the second core, s
(docs/performance.md: measured 18.4-18.7 s and 14.3-14.4 s); the estimate the notice
gives."""

COMPILATIONS = {"closed-loop": 96, "swimmer": 13}
"""numba compilations (functions and specialisations) that this process makes in a cold
one-step run of one mode alone, counted on numba's compile events (measured with the
helper process compiling the rest); the scale of the progress."""

GC_THRESHOLD = (50_000, 20, 100)
"""Python's cyclic garbage collector's thresholds while kernels compile or load: numba's
compiler allocates millions of short-lived objects beside some 2e5 long-lived ones, and
at the default first threshold (700) the collections took 14 % of the compilation's
CPU time (docs/performance.md; peak memory +3 %)."""

FURTHER = (1, 0)
"""Seconds and compilations that a second mode adds after the first (the helper
compiles it meanwhile; measured: the swimmer after the closed loop, 0.03 s loading the
helper's kernels, no compilation)."""


def cache_folder() -> Path:
    """The folder numba caches the kernels in (``NUMBA_CACHE_DIR``, see
    :func:`mtbsim._kernel_cache.use_kernel_cache`)."""
    return Path(os.environ["NUMBA_CACHE_DIR"])


def _marker(mode: str) -> Path:
    """The marker of a mode's compiled kernels, named by every version they depend on
    (also where ``NUMBA_CACHE_DIR`` is set to a folder not keyed by the sources)."""
    import numba

    from mtbsim._kernel_cache import kernel_source_hash

    name = (f"mtbsim-{__version__}-{kernel_source_hash()[:16]}-{mode}-"
            f"numba{numba.__version__}.ready")
    return cache_folder() / name


@contextlib.contextmanager
def compile_lock() -> Iterator[None]:
    """Exclusive lock on ``compile.lock`` in the cache folder, held for the block
    (every process of the machine that uses the same folder waits for it). Where the
    file cannot be opened (a read-only cache) the block runs unlocked."""
    import fcntl

    try:
        handle = open(cache_folder() / "compile.lock", "a")
    except OSError:
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


class CompileProgress:
    """Feedback while numba compiles, counted on its compile events: a notice at the
    first compilation, then a bar (terminal) or a line at each quarter (file)."""

    def __init__(self, modes: Sequence[str], quiet: bool = False,
                 stream: TextIO | None = None):
        self.quiet = quiet
        self.stream = sys.stderr if stream is None else stream
        further = len(modes) - 1
        self.seconds = max(COMPILE_SECONDS[m] for m in modes) + FURTHER[0] * further
        self.total = max(COMPILATIONS[m] for m in modes) + FURTHER[1] * further
        self.done = 0
        self.start = time.perf_counter()
        self._quarter = 0
        self._bar = None
        self._announced = False

    def started(self) -> None:
        """A compilation starts: the first one prints the notice."""
        if self.quiet or self._announced:
            return
        self._announced = True
        print(f"mtbsim: compiling the kernels (once per machine, about {self.seconds} s "
              "on an idle 2-core machine, longer on a busy one); later runs start in "
              "seconds", file=self.stream, flush=True)
        if getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, desc="compiling", unit=" functions",
                             file=self.stream, leave=False, dynamic_ncols=True)

    def compiled(self) -> None:
        """A compilation has finished."""
        self.done += 1
        if not self._announced:
            return
        if self._bar is not None:
            self._bar.update(min(1, self.total - self._bar.n))
            return
        quarter = min(3, 4 * self.done // self.total)
        if quarter > self._quarter:
            self._quarter = quarter
            print(f"mtbsim: compiling: {25 * quarter} % ({self.done} functions, "
                  f"{time.perf_counter() - self.start:.0f} s)", file=self.stream,
                  flush=True)

    def close(self) -> float:
        """End the feedback (one line, if anything was compiled); returns the seconds
        since the start."""
        seconds = time.perf_counter() - self.start
        if self._bar is not None:
            self._bar.close()
        if self._announced:
            print(f"mtbsim: kernels compiled in {seconds:.0f} s ({self.done} functions)",
                  file=self.stream, flush=True)
        return seconds


@contextlib.contextmanager
def _fewer_collections():
    """Python's garbage collector at :data:`GC_THRESHOLD` for the block."""
    before = gc.get_threshold()
    gc.set_threshold(*GC_THRESHOLD)
    try:
        yield
    finally:
        gc.set_threshold(*before)


@contextlib.contextmanager
def _counting(progress: CompileProgress):
    from numba.core import event

    class Listener(event.Listener):
        def on_start(self, ev):
            progress.started()

        def on_end(self, ev):
            progress.compiled()

    with event.install_listener("numba:compile", Listener()):
        yield


def _loaded(mode: str) -> bool:
    """Whether this process holds the compiled run loop of ``mode`` already."""
    from mtbsim.simulate import closed_loop, swimmer_run

    entry = closed_loop.advance if mode == "closed-loop" else swimmer_run.advance
    return bool(getattr(entry, "overloads", True))  # a plain function: jit disabled


def is_cold(mode: str) -> bool:
    """Whether the kernels of ``mode`` are neither in this process nor in the machine's
    cache (the next run of that mode compiles them)."""
    return not _loaded(mode) and not _marker(mode).exists()


def _one_step(scenario: Scenario) -> None:
    from mtbsim.app.run.metrics import _first_steps, _metrics_only

    _metrics_only(_first_steps(scenario))


@contextlib.contextmanager
def _two_processes(scenarios: Sequence[Scenario]) -> Iterator[None]:
    """The block compiles with a helper process on the other core
    (:mod:`mtbsim.app.run.compile_share`), where the machine has one."""
    if (os.cpu_count() or 1) < 2:
        yield
        return
    with compile_share.shared_compilation(cache_folder()):
        helper = compile_share.start_helper(scenarios)
        try:
            yield
        finally:
            compile_share.stop_helper(helper)


def ensure_compiled(scenarios: Iterable[Scenario], quiet: bool = False,
                    stream: TextIO | None = None) -> float:
    """Load the kernels of every mode of ``scenarios`` into this process, compiling
    those that are not yet in the machine's cache (once, under :func:`compile_lock`).

    Returns the seconds this process spent compiling or, the first time, loading the
    kernels from the cache under the lock (0 when the marker said they were cached or
    they were loaded already); waiting for another process's compilation is included.
    """
    with _fewer_collections():
        return _ensure_compiled(scenarios, quiet, stream)


def _ensure_compiled(scenarios, quiet, stream) -> float:
    first = {s.mode: s for s in scenarios if not _loaded(s.mode)}
    cold = [m for m in first if not _marker(m).exists()]
    for mode in first.keys() - set(cold):  # warm: load without the lock
        _one_step(first[mode])
    if not cold:
        return 0.0
    start = time.perf_counter()
    with compile_lock():
        todo = [m for m in cold if not _marker(m).exists()]  # not compiled meanwhile
        # the closed loop first: its compilation includes the swimmer's evaluation, and
        # the helper compiles the swimmer's own loop meanwhile
        todo.sort(key=lambda mode: mode != "closed-loop")
        if todo:
            progress = CompileProgress(todo, quiet=quiet, stream=stream)
            with _counting(progress), _two_processes([first[m] for m in todo]):
                for mode in todo:
                    began, before = time.perf_counter(), progress.done
                    compile_share.compile_control_part(first[mode])
                    _one_step(first[mode])
                    _marker(mode).write_text(json.dumps(
                        {"compile_s": round(time.perf_counter() - began, 2),
                         "compilations": progress.done - before}) + "\n")
            progress.close()
    for mode in set(cold) - set(todo):  # compiled by another process while we waited
        _one_step(first[mode])
    return time.perf_counter() - start
