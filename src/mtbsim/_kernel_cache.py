"""Where numba caches the compiled kernels: a folder keyed by their sources.

Numba keys each cached function on its own file's time stamp, so a cached caller keeps
the old, inlined code of a callee from another file after that file changes (an edit,
or an upgrade of the package). Keying the whole cache folder on a hash of every
kernel source means a change anywhere starts a fresh folder: the cache can never
serve code older than the sources.
"""

import hashlib
import os
import sys
from pathlib import Path

KERNEL_PACKAGES = ("physics", "control", "model", "simulate")
"""Subpackages of ``mtbsim`` whose sources are hashed (every ``.py`` file below them)."""


def kernel_source_hash(root: Path | None = None) -> str:
    """SHA-256 over the relative paths and contents of the kernel sources, hex."""
    root = Path(__file__).parent if root is None else root
    digest = hashlib.sha256()
    for package in KERNEL_PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(b"\0")
            digest.update(path.read_bytes())
            digest.update(b"\0")
    return digest.hexdigest()


def kernel_cache_dir(version: str, root: Path | None = None) -> Path:
    """``$XDG_CACHE_HOME/mtbsim/numba-<version>-<hash>`` (default ``~/.cache``)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "mtbsim" / f"numba-{version}-{kernel_source_hash(root)[:16]}"


def use_kernel_cache(version: str) -> None:
    """Set ``NUMBA_CACHE_DIR`` to :func:`kernel_cache_dir`, unless the user set it.

    The folder is created if needed; where it cannot be, a folder of the same name under
    the system's temporary folder is used. Numba reads its configuration when it is
    imported and again before each compilation; if it was imported before mtbsim, its
    configuration is reloaded here so that mtbsim's kernels (defined after this call)
    use the folder. The setting applies to the whole process, so other cached numba
    functions of the process go to the same folder.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    path = kernel_cache_dir(version)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        import tempfile

        path = Path(tempfile.gettempdir()) / f"mtbsim-{os.getuid()}" / path.name
        path.mkdir(parents=True, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    if "numba" in sys.modules:
        from numba.core import config

        config.reload_config()
