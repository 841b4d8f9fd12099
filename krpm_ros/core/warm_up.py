"""Compile (or load from the cache) every kernel of the core before a control loop needs it.

At the top of the core: it imports the modules whose kernels it runs, none of
which imports it.  The kernel modules outside the core (the mock arm's
integrator in sim/) it finds by their sources and imports by name, running
their `warm_up_kernels(arm)`: the core imports nothing of theirs.  rrl_node
calls `warm_up` before its loop starts: at once when every kernel is cached and
no other process compiles, else in a thread while its
~/status says what it waits for.  The kernels are compiled for the tree
they are installed in: setup.py's install and develop commands run this module
after colcon copies or links the package (`python -m krpm_ros.core.warm_up
ARM_FILE`), and scripts/setup.sh runs it once more, so the nodes load the cached
kernels instead of compiling.

numba's on-disk cache is not safe for processes that write it at once (numba
issues #4807 and #10128: each rewrites the index files it read before the other
wrote them), so `warm_up` holds a file lock in the cache folder (`cache_lock`):
shared while every kernel is cached (processes load side by side), exclusive
while any is missing (one process compiles, the others wait, then load what it
wrote).
"""

import argparse
import dataclasses
import fcntl
import importlib
import os
import shutil
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, NamedTuple

import numpy as np
from numba.core.dispatcher import Dispatcher

from krpm_ros.core.arm import Arm, Capsule
from krpm_ros.core.arm_file import find_arm_file, load_arm
from krpm_ros.core.collision import SHAPES, CollisionModel, Obstacle
from krpm_ros.core.collision_avoidance import avoid_collisions_kernel, collision_scale_kernel, null_space_correction
from krpm_ros.core.frames import pose_to_base
from krpm_ros.core.goal_move import goal_move
from krpm_ros.core.hard_limits import brake_to_reach
from krpm_ros.core.ik import limited_ik
from krpm_ros.core.kernels import PACKAGE, kernel_sources
from krpm_ros.core.kinematics import forward_kinematics
from krpm_ros.core.rotations import matrix_quaternion, matrix_quaternions
from krpm_ros.core.servo import Servo, ServoSettings, limit_rate_change, within_limits
from krpm_ros.core.weighting import make_weighting


LOCK_FILE = 'krpm_ros-compile.lock'  # in the cache folder: holds the process id of the process compiling
LOCK_POLL = 0.1  # s between two tries of a lock another process holds


class WarmUp(NamedTuple):
    """What a warm-up did: the seconds it took (waiting for the lock included) and the kernel
    signatures it compiled (0: every one was loaded from the cache)."""

    seconds: float
    compiled: int


def warm_up(arm: Arm, waiting: Callable[[int | None], None] = lambda holder: None,
            compiling: Callable[[], None] = lambda: None, load_only: bool = False) -> WarmUp | None:
    """Run every kernel once with `arm` (compiling them, or loading them from the cache), under cache_lock.

    A node calls it before its control loop starts, so that no control period waits for the
    compiler, which after an install or an edit of the core takes far longer than a period.

    Args:
        arm: the arm the kernels will serve.
        waiting: called with the id of the process that compiles (None if unknown) when another
            process holds the lock, before this one waits for it.
        compiling: called when this process holds the lock to compile (some kernel is not cached).
        load_only: only load the cached kernels, without waiting: None when one is missing or another
            process holds the lock to compile.

    Returns:
        The WarmUp: seconds, and how many signatures it compiled (None: load_only could not load).
    """
    start = time.perf_counter()
    before = compiled_signatures()
    with cache_lock(waiting, load_only) as exclusive:
        if exclusive is None:
            return None
        if exclusive:
            compiling()
        _run_kernels(arm)
    return WarmUp(time.perf_counter() - start, compiled_signatures() - before)


def _run_kernels(arm):
    """Every kernel of the core, called once with `arm`."""
    finite = np.isfinite(arm.lower) & np.isfinite(arm.upper)
    target = forward_kinematics(arm, np.where(finite, (arm.lower + arm.upper) / 2.0, 0.0) + 0.1)
    graded = make_weighting('graded')  # every algorithm runs through the same compiled dispatch
    goal_move(arm, arm.default_positions, target, 5, graded)
    # No trim: NOT_CONVERGED, so the joint-space fallback runs too (its search and its line)
    goal_move(arm, arm.default_positions, target, 5, graded, max_nr_iterations=0, fallback='joint_space')
    limited_ik(arm, target, [arm.default_positions], graded, restarts=0)
    servo = Servo(arm, ServoSettings(arm.velocity_limits, graded))
    servo.twist(arm.default_positions, np.full(arm.m, 0.01))
    servo.pose(arm.default_positions, target)
    servo.jog(arm.default_positions, arm.velocity_limits)
    edge = np.where(finite, arm.upper, arm.default_positions)  # every limited joint on its upper limit
    servo.twist(edge, np.full(arm.m, 0.01))  # the RRL with joints held (bounded_rrl_kernel)
    brake_to_reach(np.ones(arm.n), np.ones(arm.n), edge, arm.lower, arm.upper, arm.acceleration_limits, 0.01,
                   0.01)  # the pipeline's ReachLimit
    limit_rate_change(np.zeros(arm.n), np.ones(arm.n), arm.acceleration_limits, 0.01)  # each control period
    within_limits(np.zeros(arm.n), arm.velocity_limits)  # rrl_node's check of every command
    pose_to_base(arm, arm.default_positions, len(arm.frames) - 1, target)  # the chain's frames (twist_to_base too)
    matrix_quaternion(target.rotation)  # the poses a node publishes
    matrix_quaternions(target.rotation[None])
    _run_collision_kernels(arm)
    for name in kernel_modules_outside_the_core():  # found by their sources, not imported by the core
        importlib.import_module(name).warm_up_kernels(arm)


def _run_collision_kernels(arm):
    """The collision kernels, with two capsules of the arm's first and last links and a primitive of each kind."""
    capsules = (Capsule(1, np.zeros(3), np.full(3, 0.1), 0.05), Capsule(arm.n + 1, np.zeros(3), np.zeros(3), 0.05))
    model = CollisionModel(dataclasses.replace(arm, capsules=capsules, disabled_collisions=()))
    model.pairs = np.array([[0, 1]])  # checked even when adjacent: every kernel runs
    model.scene([Obstacle('warm-up', 0, shape, (0.1,) * SHAPES[shape][1], np.eye(3), np.full(3, 0.5))
                 for shape in SHAPES])
    model.distance_rates(model.proximity(arm.default_positions, 1.0), np.arange(3))
    model.near_pairs(arm.default_positions, 1.0, 1.0, model.scene_arrays)
    null_space_correction(np.ones((1, 3)), np.eye(3)[:1], -np.eye(3)[0], np.zeros(1), np.ones(3, bool))
    closing = -np.eye(arm.n)[0]  # joint 1 closes the pair: the damper steers
    avoid_collisions_kernel(arm.origins, arm.axes, arm.tip, arm.rows, arm.lower, arm.upper, arm.default_positions,
                            0.01 * closing, -closing[None], np.full(1, 0.05), np.full(1, 0.1), 0.01, 0.01,
                            arm.velocity_limits, arm.acceleration_limits, 0.01)
    collision_scale_kernel(np.eye(3)[:1], -np.eye(3)[0], np.full(1, 0.05), np.full(1, 0.1), 0.01, 0.01)


def kernel_modules_outside_the_core() -> list[str]:
    """The modules of the package outside the core that define kernels (krpm_ros.core.kernels.kernel_sources),
    each with a `warm_up_kernels(arm)` that runs them: the mock arm's integrator (krpm_ros.sim.kinematic).

    Returns:
        Their module names.
    """
    names = ['krpm_ros.' + '.'.join(path.relative_to(PACKAGE).with_suffix('').parts) for path in kernel_sources()]
    return [name for name in names if not name.startswith('krpm_ros.core.')]


def kernels() -> list:
    """Every compiled function of the package that is imported (the core's, once this module is; those of
    kernel_modules_outside_the_core once warm_up ran, or once they are imported).

    Returns:
        The numba Dispatchers found in the krpm_ros modules, each once.
    """
    found = {}
    for name, module in list(sys.modules.items()):
        if name.startswith('krpm_ros.') and module is not None:
            found.update({id(v): v for v in vars(module).values() if isinstance(v, Dispatcher)})
    return list(found.values())


def uncached_kernels() -> list:
    """The kernels of the core that have no cached version for this machine: `warm_up` would compile them.

    Reads numba's private cache API (Dispatcher._cache, its _cache_file._load_index() and
    codegen().magic_tuple(), as in numba 0.68.1, which requirements/ros.txt pins;
    test/core/test_warm_up.py guards it): a kernel's index is keyed by (signature, target
    machine, ...) and loads empty when the cache file is missing, written by another numba
    version, or stale for its source file (numba stamps the sha256 of the file's bytes); an edit of
    another kernel's file moves the whole cache to a new folder (krpm_ros.core.kernels).

    Returns:
        The numba Dispatchers without a cached version; empty when all are cached.
    """
    missing = []
    for kernel in kernels():
        machine = kernel.targetctx.codegen().magic_tuple()
        if not any(key[1] == machine for key in kernel._cache._cache_file._load_index()):
            missing.append(kernel)
    return missing


def cache_ready() -> bool:
    """True when every kernel of the core has a cached version for this machine (see uncached_kernels)."""
    return not uncached_kernels()


def cache_folder(kernel: Dispatcher) -> str:
    """The folder of a kernel's cache: its source's __pycache__ (or under NUMBA_CACHE_DIR), then the
    folder of this version of the kernels' sources (krpm_ros.core.kernels.CACHE_GENERATION)."""
    return kernel._cache.cache_path


def remove_old_generations() -> list:
    """Remove the caches of other versions of the kernels' sources beside this one's, in the cache folder
    of every imported kernel module (and the files of numba's own layout, directly in __pycache__).

    Returns:
        The paths removed.
    """
    old = []
    for here in sorted({Path(cache_folder(kernel)) for kernel in kernels()}):
        old += [p for p in here.parent.glob('kernels-*') if p != here] + list(here.parent.glob('*.nb[ic]')) + list(
            here.parent.glob(LOCK_FILE))
    for path in old:
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
    return old


def compiled_signatures() -> int:
    """How many kernel signatures this process compiled because the cache had none (numba's cache_misses)."""
    return sum(sum(kernel.stats.cache_misses.values()) for kernel in kernels())


@contextmanager
def cache_lock(waiting: Callable[[int | None], None] = lambda holder: None,
               load_only: bool = False) -> Iterator[bool | None]:
    """Hold the cache folder's LOCK_FILE: shared while every kernel is cached, else exclusive.

    The exclusive holder writes its process id in the file, for the waiting ones to say whom
    they wait for.  Whether the cache is complete is checked again once the exclusive lock is
    taken: the process before may have compiled everything meanwhile.  The lock goes with the
    process: one that dies (SIGKILL) while it compiles leaves it free, and the kernels it saved.

    Args:
        waiting: called with the holder's process id (None if unknown) before blocking on the lock.
        load_only: never wait, nor take the lock to compile.

    Yields:
        True when this process holds it exclusively and compiles (some kernel is not cached), False
        when it holds it shared, None when load_only could not take it shared with the cache complete.
    """
    folder = cache_folder(limit_rate_change)  # the core's cache folder
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, LOCK_FILE), 'a+') as file:
        try:
            if load_only:
                try:
                    fcntl.flock(file, fcntl.LOCK_SH | fcntl.LOCK_NB)
                except BlockingIOError:
                    yield None
                    return
                yield None if not cache_ready() else False
                return
            _lock(file, fcntl.LOCK_SH, waiting)
            exclusive = not cache_ready()
            if exclusive:  # (flock drops the shared lock, then waits for the exclusive one: no deadlock)
                _lock(file, fcntl.LOCK_EX, waiting)
                exclusive = not cache_ready()
                file.truncate(0)
                file.write(f'{os.getpid()}\n')
                file.flush()
            yield exclusive
        finally:
            fcntl.flock(file, fcntl.LOCK_UN)


def _lock(file, operation, waiting):
    """flock `file` with `operation`; while another process holds it, waiting(holder) each time the holder
    written in the file changes (the one that took it may not have written its id yet, or may have died)."""
    said = ()
    while True:
        try:
            fcntl.flock(file, operation | fcntl.LOCK_NB)
            return
        except BlockingIOError:
            file.seek(0)
            text = file.read().strip()
            holder = int(text) if text.isdigit() else None
            if holder != said:
                waiting(holder)
                said = holder
            time.sleep(LOCK_POLL)


def main(argv=None) -> None:
    """Compile (or load from the cache) every kernel: `python -m krpm_ros.core.warm_up [ARM_FILE]`.

    setup.py runs it after installing the package (with the source tree's arm file: the package
    share may not be found yet), scripts/setup.sh after building.  Then it removes the caches of
    other versions of the kernels' sources.

    Args:
        argv: the arguments (default sys.argv[1:]): an optional arm file, else the package's default arm.
    """
    parser = argparse.ArgumentParser(prog='python -m krpm_ros.core.warm_up',
                                     description='Compile (or load from the cache) every kernel of the core.')
    parser.add_argument('arm_file', nargs='?', default='', help="an arm file (default: the package's krpm4.yaml)")
    done = warm_up(load_arm(find_arm_file(parser.parse_args(argv).arm_file)),
                   waiting=lambda holder: print(f'[krpm_ros] waiting for process {holder}, which compiles the core'))
    print(f'[krpm_ros] compiled core ready in {done.seconds:.1f} s ({done.compiled} kernel signatures compiled, '
          'the rest loaded from the cache)')
    if removed := remove_old_generations():
        print(f'[krpm_ros] removed {len(removed)} files and folders of the caches of other versions of the kernels')


if __name__ == '__main__':
    main()
