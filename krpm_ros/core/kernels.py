"""The compiled core: numba settings and the layout its kernels take.

The per-step kernels (kinematics, RRL, weights, the goal-move loop) are
compiled by numba to machine code at first use and cached next to the
sources (__pycache__; NUMBA_CACHE_DIR moves it), so a step runs as one
machine-code call instead of many numpy calls on 3x3..6x7 arrays.
The cache of one version of the kernels' sources is a folder of its own,
`kernels-<digest of every kernel source of the package>` in each kernel module's
__pycache__: numba keys a cached kernel on its own file only, and a kernel
compiled with another file's kernel inside it kept the old code after that file
was edited.  krpm_ros.core.warm_up compiles them all at once (setup.py's install
and develop commands, so colcon build, and scripts/setup.sh run it; rrl_node
calls it before its loop starts).  A kernel module outside the core (the mock
arm's integrator, krpm_ros/sim/kinematic.py) defines `warm_up_kernels(arm)`,
which warm_up finds and runs.

The kernel API: a compiled function named `*_kernel` (or `algorithm_weights`)
is what another module of the core calls inside its own kernels.  An arm
reaches them as one value, `Arm.layout`, a plain tuple read by the indices
below (a kernel that needs one field takes that field: the task rows, the
translation dimension); a weighting as `weighting.kernel`, the pair (kernel
number, params).  Plain tuples and not NamedTuples: numba's dispatcher types a
namedtuple argument field by field, by name, on every call.  Even a plain
tuple costs the dispatcher more than as many positional arrays, so the two
entries Python calls every control period (rrl_step's and pose_and_jacobian's)
take their arrays positionally; bench/core_bench.py measures the step.
"""

import hashlib
import os
from pathlib import Path

import numpy as np
from numba import njit
from numba.core.caching import CompileResultCacheImpl, FunctionCache


PACKAGE = Path(__file__).parent.parent  # krpm_ros/ (as imported: the source tree or the installed one)


def kernel_sources(package: Path = PACKAGE) -> list[Path]:
    """This module and every module of the package's folders that defines a kernel (uses `@compiled`).

    Args:
        package: the krpm_ros folder.
    Returns:
        Their paths, sorted.
    """
    return [path for path in sorted(package.glob('*/*.py'))
            if path.relative_to(package).as_posix() == 'core/kernels.py' or b'@compiled' in path.read_bytes()]


def sources_digest(package: Path = PACKAGE) -> str:
    """A digest of every kernel source of the package (kernel_sources).

    Args:
        package: the krpm_ros folder.
    Returns:
        16 hex digits of the sha256 of their paths (from the package) and bytes.
    """
    h = hashlib.sha256()
    for path in kernel_sources(package):
        h.update(path.relative_to(package).as_posix().encode() + b'\0' + path.read_bytes())
    return h.hexdigest()[:16]


CACHE_GENERATION = f'kernels-{sources_digest()}'  # the cache subfolder of these sources


def _in_generation(locator):
    """A numba cache locator class whose folder is `locator`'s CACHE_GENERATION subfolder."""
    return type(locator.__name__, (locator,), {
        'get_cache_path': lambda self: os.path.join(locator.get_cache_path(self), CACHE_GENERATION)})


class _KernelCacheImpl(CompileResultCacheImpl):
    # numba's private cache API (numba 0.68.1, pinned; test/core/test_warm_up.py guards it)
    _locator_classes = [_in_generation(locator) for locator in CompileResultCacheImpl._locator_classes]


class _KernelCache(FunctionCache):
    _impl_class = _KernelCacheImpl


# error_model='numpy': a division by zero gives inf or nan (caught by the callers' checks) as in
# numpy, never an exception from inside a control step.
_njit = njit(cache=True, error_model='numpy')


def compiled(function):
    """The decorator of every kernel: numba's njit, cached in this version's CACHE_GENERATION folder."""
    kernel = _njit(function)
    kernel._cache = _KernelCache(function)
    return kernel

# The fields of Arm.layout, in order: (n, 4, 4) origins, (n, 3) axes, (4, 4) tip, the task rows
# of the 6-D Jacobian (int), the number of translational task components, (n,) lower, (n,) upper.
ARM_LAYOUT = ('origins', 'axes', 'tip', 'rows', 'translation_dim', 'lower', 'upper')
ORIGINS, AXES, TIP, ROWS, TRANSLATION_DIM, LOWER, UPPER = range(len(ARM_LAYOUT))


def as_floats(*arrays) -> list:
    """Contiguous float64 arrays, the one layout the compiled functions are built for.

    Args:
        arrays: array-likes.

    Returns:
        A list of the same number of C-contiguous float64 arrays (no copy when already so).
    """
    return [np.ascontiguousarray(a, dtype=float) for a in arrays]
