"""Provenance of a run: date, command line, host, platform, versions and git commit."""

import functools
import os
import platform
import subprocess
import sys
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

import mtbsim
from mtbsim import __version__

DEPENDENCIES = ("numpy", "numba", "llvmlite", "xarray", "h5netcdf", "h5py", "pydantic",
                "matplotlib", "tomli-w")
"""Packages whose versions the provenance records."""


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; else ``platform.processor()``): what
    speed figures and bit-for-bit comparisons of compiled code depend on."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def _git_commit() -> str | None:
    """Commit of the source tree when mtbsim runs from a git checkout (``-dirty`` when
    tracked files differ from it); None otherwise."""
    package = Path(mtbsim.__file__).resolve().parent

    def git(*args) -> str:
        # no optional locks: a run must never hold the index lock of the user's checkout
        env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}
        return subprocess.run(["git", "-C", str(package), *args], capture_output=True,
                              text=True, timeout=10, check=True, env=env).stdout.strip()

    try:
        top, commit = git("rev-parse", "--show-toplevel", "HEAD").split()
        if Path(top).resolve() / "src" / "mtbsim" != package:
            return None  # an installed copy inside some other repository
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, ValueError, subprocess.SubprocessError):
        return None
    return commit + ("-dirty" if dirty else "")


@functools.cache
def _installation() -> tuple:
    """The facts of this process that do not change while it runs (its code was
    imported once): host, platform, versions, git commit; looked up once (~30 ms)."""
    versions = {}
    for name in DEPENDENCIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return (("host", platform.node()), ("platform", platform.platform()),
            ("python", platform.python_version()), ("mtbsim_version", __version__),
            ("git_commit", _git_commit()), ("dependencies", tuple(versions.items())))


def run_information() -> dict:
    """Provenance of a run about to start: date (UTC), command line, host, platform,
    the versions of Python, mtbsim and its dependencies, and the git commit of the
    sources when there is one. :func:`simulate` adds ``compile_s`` and
    ``wall_time_s``."""
    information = {"date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                   "command": list(sys.argv), **dict(_installation())}
    information["dependencies"] = dict(information["dependencies"])
    return information
