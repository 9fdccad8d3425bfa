"""The compiler of every kernel: numba's ``njit`` without the C-callable wrapper.

numba gives each compiled function two wrappers besides its own code: one that Python
calls (argument unboxing) and one with a C calling convention, for taking the function's
address (``cfunc``, first-class function arguments). No kernel here is ever called
through a C pointer, and the second wrapper took about 5 % of a cold compilation
(docs/performance.md, "Compilation"); everything else is numba's ``njit`` as it is.
"""

from functools import partial

from numba import njit as _numba_njit

njit = partial(_numba_njit, no_cfunc_wrapper=True)
"""``numba.njit`` with ``no_cfunc_wrapper=True``; takes numba's options."""
