"""The compiled core's cache check (krpm_ros.core.warm_up.cache_ready): rrl_node compiles at start, in a
thread and saying so, only when it is False; it reads numba's private cache API, guarded here."""

import os
import subprocess
import sys

from krpm_ros.core.warm_up import cache_ready, kernels, uncached_kernels

CHECK = 'from krpm_ros.core.warm_up import cache_ready, uncached_kernels; print(cache_ready(), len(uncached_kernels()))'


def test_every_kernel_is_cached_in_the_set_up_tree():
    # scripts/setup.sh (and setup.py's develop/install commands) ran warm_up: a kernel warm_up does not
    # run would be compiled in a control period, and would make rrl_node compile at every start.
    assert len(kernels()) >= 30
    assert uncached_kernels() == [] and cache_ready()


def test_an_empty_cache_is_not_ready(tmp_path):
    # NUMBA_CACHE_DIR moves numba's cache: here to an empty folder, as a fresh install without its cache.
    run = subprocess.run([sys.executable, '-c', CHECK], env={**os.environ, 'NUMBA_CACHE_DIR': str(tmp_path)},
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ['False', str(len(kernels()))]
