"""The self-describing result of a run, and saving it without losing anyone's files.

A result folder holds ``result.nc``, ``metrics.json``, ``provenance.json``,
``scenario.toml``, the figures and a marker file ``.mtbsim-result`` that lists them.
Saving follows three rules:

- A folder that exists and is not empty is never touched unless asked
  (``overwrite=True``, ``mtbsim run --force``), and even then only when it holds an
  mtbsim result (the marker) and nothing but the files that result lists (the files
  that ``plot``, ``export``, ``animate`` and ``report`` write into it are added to the
  list, :func:`record_files`).
- The files are written into a scratch folder ``.NAME.run.XXXXXXXX`` beside the target
  and moved in place at the end (an existing result is exchanged with it in one
  ``renameat2`` call where the file system supports it, else by two renames), so an
  interrupted save leaves no half-written result; the scratch folder is removed on any
  error.
- A lock file ``.NAME.lock`` beside the target keeps two processes from writing one
  folder.

Folders and files are created with the user's umask.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import json
import os
import re
import secrets
import shutil
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from mtbsim import __version__
from mtbsim.app.config.loading import build_scenario, scenario_to_toml
from mtbsim.model.scenario import Scenario

if TYPE_CHECKING:
    import xarray as xr

NETCDF_ENGINE = "h5netcdf"

MARKER = ".mtbsim-result"
"""Name of the marker file of a result folder (JSON: format, mtbsim version, files)."""

MARKER_FORMAT = 1


class OutputError(Exception):
    """An output path that cannot be written without losing or replacing something, or
    that cannot be written at all; the message names the path."""


def _absolute(directory: str | Path) -> Path:
    path = Path(os.path.abspath(directory))  # normalises "." and ".." without resolving links
    if not path.name:
        raise OutputError(f"{path}: not a folder that can hold a result")
    return path


def _fresh_folder(parent: Path, prefix: str) -> Path:
    """A new empty folder ``parent/<prefix><8 hex digits>``, made with the user's umask
    (``tempfile.mkdtemp`` would make it 0700)."""
    while True:
        path = parent / f"{prefix}{secrets.token_hex(4)}"
        try:
            path.mkdir()
        except FileExistsError:
            continue
        return path


def scratch_folders(directory: str | Path) -> list[Path]:
    """The scratch folders ``.NAME.run.*`` of a result folder (left by a killed run)."""
    target = _absolute(directory)
    pattern = re.compile(rf"\.{re.escape(target.name)}\.run\.[0-9a-f]{{8}}")
    if not target.parent.is_dir():
        return []
    return [p for p in target.parent.iterdir() if pattern.fullmatch(p.name)]


def remove_scratch(directory: str | Path) -> None:
    """Remove the scratch folders of a result folder (call it holding :func:`lock`)."""
    for path in scratch_folders(directory):
        shutil.rmtree(path, ignore_errors=True)


def _make_parent(target: Path) -> None:
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{target.parent}: exists and is not a folder") from None
    except OSError as exc:
        raise OutputError(f"{target.parent}: cannot create the folder: "
                          f"{exc.strerror or exc}") from None


@contextlib.contextmanager
def lock(directory: str | Path) -> Iterator[None]:
    """Hold the lock of a result folder: the lock file ``.NAME.lock`` beside it.

    The lock is an ``flock`` on that file, released by the system if the process dies;
    the file is removed on release. Creates the parent folder if needed.

    Raises
    ------
    OutputError
        If another process holds the lock or the parent folder cannot be written.
    """
    target = _absolute(directory)
    _make_parent(target)
    path = target.parent / f".{target.name}.lock"
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:
            raise OutputError(f"{target.parent}: cannot write here: "
                              f"{exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise OutputError(f"{target}: another mtbsim process is writing this result "
                              f"(lock {path.name})") from None
        try:
            if os.path.samestat(os.fstat(fd), os.stat(path)):
                break  # not removed by the previous holder between our open and flock
        except FileNotFoundError:
            pass
        os.close(fd)
    try:
        yield
    finally:
        os.unlink(path)
        os.close(fd)


def _listed_files(folder: Path) -> set[str] | None:
    """The files a result folder's marker lists, or None when it has no valid marker."""
    try:
        marker = json.loads((folder / MARKER).read_text())
        return set(marker["files"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def check_target(directory: str | Path, overwrite: bool = False) -> None:
    """Refuse a result folder that saving would have to delete something from.

    Free: a folder that does not exist or is empty. With ``overwrite``, also a folder
    holding an mtbsim result and only the files that result lists.

    Raises
    ------
    OutputError
        Naming the folder and the reason.
    """
    target = _absolute(directory)
    if target.is_symlink():
        raise OutputError(f"{target}: is a symbolic link; not replaced")
    if not target.exists():
        return
    if not target.is_dir():
        raise OutputError(f"{target}: exists and is not a folder")
    entries = {p.name for p in target.iterdir()}
    if not entries:
        return
    if not overwrite:
        raise OutputError(f"{target}: exists and is not empty; --force (overwrite=True) "
                          "replaces an earlier mtbsim result")
    listed = _listed_files(target)
    if listed is None:
        raise OutputError(f"{target}: not an mtbsim result (no {MARKER}); not replaced: "
                          "remove it yourself or write elsewhere")
    extra = sorted(entries - listed - {MARKER})
    if extra:
        raise OutputError(f"{target}: holds files mtbsim did not write "
                          f"({', '.join(extra)}); not replaced")


def record_files(folder: str | Path, names: Collection[str]) -> None:
    """Add files that mtbsim wrote into a result folder after the run (``plot``,
    ``export``, ``animate``, ``report``) to its marker, so that ``--force`` may replace
    the folder; a folder without a valid marker is left alone."""
    folder = Path(folder)
    listed = _listed_files(folder)
    if listed is None or set(names) <= listed:
        return
    marker = json.loads((folder / MARKER).read_text())
    marker["files"] = sorted(listed | set(names))
    tmp = folder / f"{MARKER}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(marker, indent=2) + "\n")
    os.replace(tmp, folder / MARKER)


def _write_marker(folder: Path) -> None:
    files = sorted(p.name for p in folder.iterdir())
    text = json.dumps({"mtbsim_result": MARKER_FORMAT, "mtbsim_version": __version__,
                       "files": files}, indent=2)
    (folder / MARKER).write_text(text + "\n")


_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False where the
    system or the file system does not offer it."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    status = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b),
                       _RENAME_EXCHANGE)
    return status == 0


def _move_in(folder: Path, target: Path) -> None:
    """Put the finished ``folder`` at ``target``, replacing an earlier result there."""
    if target.is_dir() and any(target.iterdir()):
        if _exchange(folder, target):
            shutil.rmtree(folder)  # now the earlier result
            return
        old = _fresh_folder(target.parent, f".{target.name}.old.")
        os.rename(target, old)
        try:
            os.rename(folder, target)
        except BaseException:
            os.rename(old, target)
            raise
        shutil.rmtree(old)
    else:
        os.rename(folder, target)  # replaces an empty folder


@contextlib.contextmanager
def staged(directory: str | Path, overwrite: bool = False) -> Iterator[Path]:
    """Yield a scratch folder to write a result into; move it to ``directory`` at the end.

    Call it holding :func:`lock`. The target is checked (:func:`check_target`) before
    and again after the writing; on any error or interruption while writing, the
    scratch folder is removed. If the target changed during the run so that it can no
    longer be replaced, the finished result is kept in a visible folder beside it, named
    in the error.
    """
    target = _absolute(directory)
    check_target(target, overwrite)
    _make_parent(target)
    folder = _fresh_folder(target.parent, f".{target.name}.run.")
    try:
        yield folder
        _write_marker(folder)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    try:
        check_target(target, overwrite)
    except OutputError as exc:
        kept = target.parent / f"{target.name}.unsaved-{folder.name[-8:]}"
        os.rename(folder, kept)
        raise OutputError(f"{exc}; the new result is kept in {kept}") from None
    _move_in(folder, target)


class Result:
    """Time series, metrics, provenance and the resolved scenario of one run.

    Attributes
    ----------
    dataset : xarray.Dataset
        Named time series, each with a ``units`` attribute; the attributes of the
        dataset carry the resolved scenario (TOML), the mtbsim version, the seed and the
        provenance. A result streamed to disk opens its file lazily on first access.
    metrics : dict
        Scalar summaries (SI units in the key names); identical runs give identical
        metrics.
    scenario : Scenario
        The resolved scenario that produced the run.
    provenance : dict
        How and where the run was made: wall time, date, host, versions, git commit
        (:func:`mtbsim.app.run.provenance.run_information`); empty when unknown.
    """

    def __init__(self, dataset: xr.Dataset | None, metrics: dict, scenario: Scenario,
                 path: Path | None = None, provenance: dict | None = None):
        self._dataset = dataset
        self._path = None if path is None else Path(path)
        self.metrics = metrics
        self.scenario = scenario
        self.provenance = {} if provenance is None else provenance

    @property
    def dataset(self) -> xr.Dataset:
        """The time series as an :class:`xarray.Dataset`."""
        if self._dataset is None:
            import xarray as xr

            self._dataset = xr.open_dataset(self._path, engine=NETCDF_ENGINE,
                                             decode_times=False)
        return self._dataset

    def series(self) -> dict:
        """The time series as ``{name: numpy array}`` (what the figures consume)."""
        if self._dataset is None:
            from mtbsim.app.results.netcdf import read_series

            return read_series(self._path)
        return {k: v.values for k, v in self.dataset.variables.items()}

    def close(self) -> None:
        """Release the file behind a streamed result."""
        if self._dataset is not None and self._path is not None:
            self._dataset.close()

    def write_files(self, folder: str | Path, figures: bool = True) -> None:
        """Write the result's files into an existing folder, with no checks.

        ``result.nc`` (copied, unless the result was streamed to ``folder/result.nc``),
        ``metrics.json``, ``provenance.json``, ``scenario.toml`` and the figures. Use
        :meth:`save` unless you manage the folder yourself.
        """
        from mtbsim.app.results.netcdf import write_dataset

        folder = Path(folder)
        nc = folder / "result.nc"
        if self._path is None:
            write_dataset(self.dataset, nc)
        elif not (nc.exists() and nc.samefile(self._path)):
            shutil.copyfile(self._path, nc)
        (folder / "metrics.json").write_text(json.dumps(self.metrics, indent=2) + "\n")
        (folder / "provenance.json").write_text(json.dumps(self.provenance, indent=2)
                                                + "\n")
        (folder / "scenario.toml").write_text(scenario_to_toml(self.scenario))
        if figures:  # matplotlib only where it draws
            from mtbsim.app.figures.plots import save_figures

            save_figures(self.series(), folder, scenario=self.scenario)

    def save(self, directory: str | Path, figures: bool = True,
             overwrite: bool = False) -> Path:
        """Save the result into folder ``directory``, atomically.

        Parameters
        ----------
        directory : path
            The result folder; it must not exist or be empty.
        figures : bool
            Also write the figures.
        overwrite : bool
            Replace an earlier mtbsim result in ``directory`` (never anything else).

        Raises
        ------
        OutputError
            If ``directory`` holds anything that saving would delete (see the module
            notes), or another process is writing it.
        """
        with lock(directory), staged(directory, overwrite) as folder:
            self.write_files(folder, figures)
        return Path(directory)

    @classmethod
    def load(cls, directory: str | Path) -> Result:
        """Read a saved result back."""
        import tomllib

        import xarray as xr

        directory = Path(directory)
        dataset = xr.load_dataset(directory / "result.nc", engine=NETCDF_ENGINE,
                                  decode_times=False)
        metrics = json.loads((directory / "metrics.json").read_text())
        provenance_file = directory / "provenance.json"
        provenance = (json.loads(provenance_file.read_text()) if provenance_file.is_file()
                      else {})
        tree = tomllib.loads((directory / "scenario.toml").read_text())
        return cls(dataset, metrics, build_scenario(tree), provenance=provenance)
