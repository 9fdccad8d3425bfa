"""Array aliases of the annotations (the kernels' arrays are float64 or int64).

Physics is the lowest layer, so every layer may import these.
"""

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
"""A float64 array (SI values; the shape is in each docstring)."""

IntArray = NDArray[np.int64]
"""An int64 array (indices, joint types)."""
