"""The compiled core: numba settings and the array layout its functions take.

The per-step kernels (kinematics, RRL, weights, the goal-move loop) are
compiled by numba to machine code at first use and cached next to the
sources (__pycache__; NUMBA_CACHE_DIR moves it), so a step costs
microseconds instead of the tens of microseconds of separate numpy calls
on 3x3..6x7 arrays.  krpm_ros.core.warm_up compiles them all at once
(scripts/setup.sh runs it; rrl_node calls it before its loop starts).
"""

import numpy as np
from numba import njit

# error_model='numpy': a division by zero gives inf or nan (caught by the callers' checks) as in
# numpy, never an exception from inside a control step.
compiled = njit(cache=True, error_model='numpy')


def as_floats(*arrays):
    """Contiguous float64 arrays, the one layout the compiled functions are built for."""
    return [np.ascontiguousarray(a, dtype=float) for a in arrays]
