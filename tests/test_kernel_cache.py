"""numba's cache never serves code older than the sources (issue 7)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import mtbsim
from mtbsim._kernel_cache import kernel_cache_dir, kernel_source_hash, use_kernel_cache

PACKAGE = Path(mtbsim.__file__).parent

CALLEE = '''from numba import njit


@njit(cache=True, inline="always")
def callee(x):
    return x + {increment}
'''

CALLER = '''from numba import njit

from mtbsim.physics._probe_callee import callee


@njit(cache=True)
def caller(x):
    return 2.0 * callee(x)
'''


def _copy_package(tmp_path: Path) -> Path:
    root = tmp_path / "site"
    shutil.copytree(PACKAGE, root / "mtbsim",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    (root / "mtbsim" / "physics" / "_probe_caller.py").write_text(CALLER)
    return root


def _call(root: Path, cache_home: Path) -> tuple[float, str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(root), XDG_CACHE_HOME=str(cache_home))
    code = ("import os; from mtbsim.physics._probe_caller import caller; "
            "print(caller(1.0)); print(os.environ['NUMBA_CACHE_DIR'])")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True, cwd=root)
    value, folder = proc.stdout.split()
    return float(value), folder


def test_a_cached_caller_sees_an_edited_callee_of_another_file(tmp_path):
    """Numba keys a cached function on its own file only: on the old in-tree cache the
    second call returned 4.0, the caller's stale inlined copy of the old callee."""
    root = _copy_package(tmp_path)
    callee = root / "mtbsim" / "physics" / "_probe_callee.py"
    callee.write_text(CALLEE.format(increment="1.0"))
    first, folder = _call(root, tmp_path / "cache")
    assert first == 4.0
    assert Path(folder).is_relative_to(tmp_path / "cache")
    assert any(Path(folder).rglob("*_probe_caller*.nbi"))  # it was cached there
    callee.write_text(CALLEE.format(increment="2.0"))
    second, other = _call(root, tmp_path / "cache")
    assert second == 6.0
    assert other != folder
    third, again = _call(root, tmp_path / "cache")  # unchanged sources: same folder
    assert third == 6.0 and again == other


def test_the_folder_is_keyed_by_every_kernel_source(tmp_path):
    root = tmp_path / "mtbsim"
    for package in ("physics", "control", "model", "simulate", "app"):
        (root / package).mkdir(parents=True)
        (root / package / "a.py").write_text("x = 1\n")
    base = kernel_source_hash(root)
    assert kernel_source_hash(root) == base
    for package in ("physics", "control", "model", "simulate"):
        (root / package / "a.py").write_text("x = 2\n")
        assert kernel_source_hash(root) != base
        base = kernel_source_hash(root)
    (root / "app" / "a.py").write_text("x = 2\n")  # not compiled: same folder
    assert kernel_source_hash(root) == base
    assert kernel_cache_dir("9.9", root).name == f"numba-9.9-{base[:16]}"


def test_a_cache_folder_set_by_the_user_is_kept(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    use_kernel_cache("0")
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path)
