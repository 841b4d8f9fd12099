"""The compiled core's cache check (krpm_ros.core.warm_up.cache_ready): rrl_node compiles at start, in a
thread and saying so, only when it is False; it reads numba's private cache API, guarded here."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import krpm_ros.core
from krpm_ros.core.kernels import CACHE_GENERATION, sources_digest
from krpm_ros.core.warm_up import cache_folder, cache_ready, kernels, uncached_kernels
from krpm_ros.sim.kinematic import hard_stop_step

# The core's kernels and the mock arm's (sim/, imported here too)
CHECK = ('import krpm_ros.sim.kinematic; from krpm_ros.core.warm_up import cache_ready, uncached_kernels; '
         'print(cache_ready(), len(uncached_kernels()))')


def test_every_kernel_is_cached_in_the_set_up_tree():
    # scripts/setup.sh (and setup.py's develop/install commands) ran warm_up: a kernel warm_up does not
    # run would be compiled in a control period, and would make rrl_node compile at every start.
    assert len(kernels()) >= 30 and hard_stop_step in kernels()  # outside the core: warm_up finds it by its source
    assert uncached_kernels() == [] and cache_ready()


def test_an_empty_cache_is_not_ready(tmp_path):
    # NUMBA_CACHE_DIR moves numba's cache: here to an empty folder, as a fresh install without its cache.
    run = subprocess.run([sys.executable, '-c', CHECK], env={**os.environ, 'NUMBA_CACHE_DIR': str(tmp_path)},
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ['False', str(len(kernels()))]


def test_an_edit_of_any_kernel_source_moves_every_kernel_to_a_new_cache_folder(tmp_path):
    """numba keys a kernel's cache on its own file: goal_move's loop, compiled with weighting's kernels inside,
    kept the old weights after weighting.py was edited. The cache folder is named by all kernel sources of the
    package, the mock arm's integrator in sim/ among them."""
    package = Path(krpm_ros.core.__file__).parent.parent
    folders = {cache_folder(kernel) for kernel in kernels()}
    assert folders == {os.path.join(package, part, '__pycache__', CACHE_GENERATION) for part in ('core', 'sim')}
    copy = tmp_path / 'krpm_ros'
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns('__pycache__'))
    assert f'kernels-{sources_digest(copy)}' == CACHE_GENERATION
    before = sources_digest(copy)
    (copy / 'core' / 'controller.py').write_text((copy / 'core' / 'controller.py').read_text() + '\n# no kernel\n')
    assert sources_digest(copy) == before  # a module without kernels keeps the cache
    for source in ('core/weighting.py', 'sim/kinematic.py'):
        edited = sources_digest(copy)
        (copy / source).write_text((copy / source).read_text() + '\n# an edit\n')
        assert sources_digest(copy) != edited, source
