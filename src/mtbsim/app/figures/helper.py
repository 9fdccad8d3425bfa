"""A process that draws one run's figures, started before the run needs them.

Importing matplotlib takes ~0.4 s and drawing a closed-loop run's five figures ~0.7 s,
both on one core, after the run. ``mtbsim run`` of one scenario starts a
:class:`FigureHelper` while it prepares the run (loading the kernels, checking the
folders): the helper imports matplotlib on the other core meanwhile, and when the run
sends its series it draws the figures in two processes (itself and one fork of itself,
the figures taken alternately), into the run's scratch folder, before the run's folder
is renamed into place. The files are the ones :func:`~mtbsim.app.figures.plots.save_figures`
writes, drawn by the same code.

The helper is a forked child of the command's process; the run's worker process, forked
later, inherits the connection to it. One helper serves one request (one run).
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Mapping

    import numpy as np

    from mtbsim.model.scenario import Scenario


class FigureHelper:
    """A forked process that has imported the figures' modules and draws one run's
    figures on request (:meth:`submit`, then :meth:`wait`).

    Start it in the command's process before the worker that runs the scenario is
    forked; :meth:`close` it in the same process once the run is over.
    """

    def __init__(self) -> None:
        ctx = multiprocessing.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._process = ctx.Process(target=_serve, args=(child, self._conn), daemon=True,
                                    name="mtbsim-figures")
        self._process.start()
        child.close()
        self._pending = False

    def submit(self, series: Mapping[str, np.ndarray], out: Path,
               scenario: Scenario | None = None, fmt: str = "png", dpi: float = 100) -> None:
        """Send a run's series to be drawn into folder ``out`` (returns at once).

        Parameters
        ----------
        series : dict
            Series names to arrays (``Result.series()``).
        out : path
            Folder of the figures.
        scenario : Scenario, optional
            Names the figures (see :func:`~mtbsim.app.figures.plots.figure_options`).
        fmt : {"png", "pdf", "svg"}
        dpi : float
            Resolution of raster output, dots per inch.
        """
        from mtbsim.app.figures.options import figure_options

        self._conn.send({"series": dict(series), "out": Path(out), "fmt": fmt, "dpi": dpi,
                         **figure_options(scenario)})
        self._pending = True

    def wait(self) -> list[Path]:
        """The files of the request sent by :meth:`submit`, once all are written.

        Raises
        ------
        Exception
            What drawing raised (a figure's error, a full disk), or ``RuntimeError``
            if the helper ended without an answer.
        """
        if not self._pending:
            raise RuntimeError("no figures were submitted to the helper")
        self._pending = False
        try:
            status, value = self._conn.recv()
        except (EOFError, OSError):
            raise RuntimeError("the figure helper ended without drawing the figures "
                               "(killed?)") from None
        if status == "error":
            raise value
        return value

    def close(self) -> None:
        """End the helper (it ends by itself once it has answered its request)."""
        self._conn.close()
        self._process.join(timeout=5)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join()


def _serve(conn, parent_end) -> None:
    """The helper's life: import the figures, answer one request, end."""
    parent_end.close()  # so that the connection reads EOF once the command has ended
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the command's process ends it
    from mtbsim.app.figures import plots  # the point: matplotlib before it is needed

    try:
        request = conn.recv()
    except (EOFError, OSError):  # the run ended or failed before its figures
        return
    try:
        tasks = plots.figure_tasks(**request)
        conn.send(("ok", _draw_in_two(tasks)))
    except Exception as exc:  # answered to the run, which raises it
        conn.send(("error", _picklable(exc)))


def _draw_in_two(tasks: list) -> list[Path]:
    """Run ``tasks`` in this process and in a fork of it (every second task), the
    files returned in the tasks' order."""
    if len(tasks) < 2:
        return [path for task in tasks for path in task()]
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the fork: the odd tasks; it never returns into the helper's code
        code = 1
        try:
            os.close(read)
            try:
                answer = ("ok", [task() for task in tasks[1::2]])
                code = 0
            except Exception as exc:
                answer = ("error", _picklable(exc))
            with os.fdopen(write, "wb") as pipe:
                pickle.dump(answer, pipe)
        finally:
            os._exit(code)
    os.close(write)
    # ended by the command (an interrupted run): the fork goes too, drawing into a
    # folder that is being removed
    before = signal.signal(signal.SIGTERM, lambda signum, frame: _end(pid))
    try:
        mine = [task() for task in tasks[0::2]]
    finally:
        with os.fdopen(read, "rb") as pipe:
            try:
                status, theirs = pickle.load(pipe)
            except EOFError:
                status, theirs = "error", RuntimeError("a figure process ended early")
        os.waitpid(pid, 0)
        signal.signal(signal.SIGTERM, before)
    if status == "error":
        raise theirs
    files = [None] * len(tasks)
    files[0::2], files[1::2] = mine, theirs
    return [path for paths in files for path in paths]


def _end(pid: int) -> None:
    """Kill the fork ``pid`` and end this process (its SIGTERM handler)."""
    try:
        os.kill(pid, signal.SIGKILL)
    finally:
        os._exit(1)


def _picklable(exc: Exception) -> Exception:
    """``exc`` if it survives pickling, else a ``RuntimeError`` with its text."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")
    return exc
