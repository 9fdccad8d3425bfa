"""The kernels' compiler (mtbsim.physics.jit, issue 17): no Python wrapper where only
compiled code calls, one compilation per type, and the answer the same either way."""

import numpy as np
import pytest
from numba.core import config

from mtbsim.physics import jit

pytestmark = pytest.mark.skipif(config.DISABLE_JIT, reason="numba's compiler only")


@jit.njit
def scaled_sum(x, k):
    s = 0.0
    for i in range(x.shape[0]):
        s += k * x[i]
    return s


@jit.njit(cache=True)
def cached_sum(x, k):
    return scaled_sum(x, k)


@jit.njit
def two_constants(x):
    return scaled_sum(x, 2) + scaled_sum(x, 3)  # two literal ints, one type


@jit.njit(entry=True)
def entry_twice(x):
    return two_constants(x)


def test_a_kernel_called_with_constants_is_compiled_once_for_their_type():
    x = np.arange(4.0)
    assert entry_twice(x) == 5 * 6.0
    assert scaled_sum.signatures == [(scaled_sum.signatures[0][0], jit.types.int64)]
    assert two_constants.signatures == entry_twice.signatures


def test_only_entries_keep_numbas_python_wrapper():
    x = np.arange(4.0)
    entry_twice(x)
    assert scaled_sum.targetoptions["no_cpython_wrapper"] is True
    assert "no_cpython_wrapper" not in entry_twice.targetoptions
    internal = scaled_sum.overloads[scaled_sum.signatures[0]]
    assert internal.fndesc.llvm_cpython_wrapper_name not in internal.library.get_llvm_str()
    outer = entry_twice.overloads[entry_twice.signatures[0]]
    assert outer.fndesc.llvm_cpython_wrapper_name in outer.library.get_llvm_str()


def test_a_kernel_called_from_python_answers_through_its_own_cached_copy():
    x = np.linspace(0.0, 1.0, 7)
    assert cached_sum(x, 1.5) == pytest.approx(1.5 * x.sum(), rel=1e-15)
    copy = cached_sum._python_copy
    assert copy is not cached_sum and copy.py_func.__code__ is cached_sum.py_func.__code__
    assert copy.py_func.__qualname__ == "cached_sum" + jit.PYTHON_COPY
    assert "no_cpython_wrapper" not in copy.targetoptions
    # cached apart: the two compilations never share an index file
    assert copy._cache._cache_file._index_name != cached_sum._cache._cache_file._index_name
    assert cached_sum.signatures == []  # the kernel itself: never compiled for Python
