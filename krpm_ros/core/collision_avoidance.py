"""The collision stages of the pipeline: the redundancy steers clear, and a floor slows and halts the arm.

Each period the distances of the arm's capsule pairs and of the capsules to the scene's obstacles
(core/collision.py) are computed once; the pairs inside their proximity threshold d_t
(self_collision_proximity_threshold or scene_collision_proximity_threshold) are near.  For a near pair at
distance d, with g its row of the distance's Jacobian (d' = g w) and d_h the collision_halt_distance:

    AvoidCollisions (collision_avoidance redundancy; before the acceleration limit): a velocity damper
    (after Faverjon and Tournassoud 1987): a near pair does not close, and opens nearer its halt distance,

        g w >= b = e v (d_t - d) / (d_t - d_h),   v = max_linear_speed, e = ESCAPE_SHARE,

    kept by motion in the null space of the task, N = I - J^+ J (Maciejewski and Klein 1985):

        w' = w + N G^T lambda,   (G N G^T + mu I) lambda = b - G w   over the pairs it binds, lambda >= 0,

    so the hand keeps its twist while the elbow moves away; joints held by their reach limits take no part,
    and no joint passes its velocity limit for it.  When a closing pair is one the null space cannot move
    (N g = 0: a link the hand carries, whose motion is the task), nothing is steered: the floor halts it.

    SlowForCollisions (always, with check_collisions; after the reach limit): MoveIt Servo's behaviour as the
    floor.  While a near pair closes (g w < 0), every rate is scaled by

        s = min over the closing pairs of  min(sqrt((d - d_h) / (d_t - d_h)), (d - d_h) / (-g w T)),

    (1 at d_t, 0 at d_h, and never a step past d_h within the period T), and 0 within HALT_BAND of d_h.  The
    square root brakes the approach as a constant deceleration does, to a stop at d_h in finite time (a
    linear ramp would approach it ever slower, as MoveIt Servo's exponential one does).  ~/status:
    DECELERATE_FOR_COLLISION below 1, HALT_FOR_COLLISION at 0.  Motion that opens every near gap is never
    slowed.
"""

import math
from typing import NamedTuple

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.collision import REDUNDANCY, CollisionModel, Proximity
from krpm_ros.core.hard_limits import braking_bounds, largest_share
from krpm_ros.core.kernels import as_floats, compiled
from krpm_ros.core.kinematics import pose_and_jacobian_arrays
from krpm_ros.core.rrl import cholesky_solve_kernel, symmetric_eigen_kernel
from krpm_ros.core.stage import Step, TickState
from krpm_ros.core.status import Code

ESCAPE_SHARE = 0.1  # of max_linear_speed: how fast a near pair opens at the halt distance (0 at the threshold)
HALT_BAND = 5e-4  # m beyond the halt distance that count as on it
ACTIVE_SET_PASSES = 4  # the pairs bound by the damper: a pass drops those pulled (lambda < 0), adds those broken
STEERABLE = 1e-6  # |N g| / |g| at or below which a pair is not steerable (0 but for rounding)
REGULARIZATION = 1e-6  # mu, relative to the largest diagonal of G N G^T: a pair the null space cannot move stays


class Near(NamedTuple):
    """The pairs inside their thresholds at one configuration."""

    rows: np.ndarray  # (k,) int, indices in the Proximity
    distances: np.ndarray  # (k,) m
    thresholds: np.ndarray  # (k,) m
    rates: np.ndarray  # (k, n): G, d' = G w
    closest: int  # the index in rows of the nearest pair
    proximity: Proximity  # all of the configuration's pairs


class CollisionCheck:
    """The near pairs of the tick, computed once for the stages that share it.

    arm: the arm (its capsules).  The scene: `scene(obstacles)`, replaced whole (safe from another thread).
    """

    def __init__(self, arm: Arm):
        self.model = CollisionModel(arm)
        self._seen = (None, None, None)  # (tick, q, Near) of the last computation

    def scene(self, obstacles) -> None:
        """Check against these obstacles from the next tick on (core.collision.Obstacle, the whole scene)."""
        self.model.scene(obstacles)

    def near(self, state: TickState) -> Near | None:
        """The near pairs at state.q (None: none, or no joint angles yet, or check_collisions off).

        Args:
            state: the tick's TickState.
        Returns:
            The Near pairs, or None.
        """
        s = state.settings
        if not s.check_collisions or state.q is None:
            return None
        tick, q, near = self._seen
        if tick == state.tick and q is state.q:
            return near
        scene = self.model.scene_arrays  # read once: the executor thread may replace the scene
        if self.model.checks_nothing(scene):
            near = None
        else:
            proximity, rows, distances, thresholds, rates = self.model.near_pairs(
                state.q, s.self_collision_proximity_threshold, s.scene_collision_proximity_threshold, scene)
            near = Near(rows, distances, thresholds, rates, int(np.argmin(distances)), proximity) if rows.size else None
        self._seen = (state.tick, state.q, near)
        return near

    def describe(self, near: Near, index: int) -> str:
        """'panda_link3 and obstacle 'box' at 12.3 mm' for near pair `index`."""
        return f'{self.model.pair(near.proximity, int(near.rows[index])).text} at {1e3 * near.distances[index]:.1f} mm'


class AvoidCollisions:
    """Rate stage: the velocity damper kept by the null space of the task (module docstring)."""

    def __init__(self, arm: Arm, check: CollisionCheck):
        self.arm, self.check = arm, check

    def __call__(self, state: TickState, rates: np.ndarray) -> Step:
        s = state.settings
        if s.collision_avoidance != REDUNDANCY or not rates.any():
            return Step(rates)
        near = self.check.near(state)
        if near is None:
            return Step(rates)
        arm, limits = self.arm, s.hard_limits
        avoided, steered = avoid_collisions_kernel(
            arm.origins, arm.axes, arm.tip, arm.rows, arm.lower, arm.upper, *as_floats(state.q, rates), near.rates,
            near.distances, near.thresholds, s.collision_halt_distance, ESCAPE_SHARE * s.max_linear_speed,
            limits.velocity_limits, limits.accelerations, s.period)
        if not steered:
            return Step(rates)
        return Step(avoided, f'steering clear of {self.check.describe(near, near.closest)}')

    def reset(self) -> None:
        pass


def null_space_correction(J: np.ndarray, G: np.ndarray, rates: np.ndarray, floor: np.ndarray,
                          free: np.ndarray) -> np.ndarray | None:
    """The change of the rates in the null space of the task that keeps G w >= floor, over the pairs it binds.

    Args:
        J: (m, n) the task Jacobian.
        G: (k, n) the near pairs' rows (d' = G w).
        rates: (n,) w.
        floor: (k,) the smallest d' allowed, m/s.
        free: (n,) bool, the joints that may change.
    Returns:
        (n,) the change N G_A^T lambda (lambda >= 0 over the bound pairs A), or None when none helps or the
        task itself closes a gap (the pair of a body the null space does not move is closing).

    Example: a 3-joint arm (unit links along x), task the hand's x only; the elbow (joint 2's point) must
    not move down: the correction keeps the hand's x rate and meets the floor.

    >>> J = np.ones((1, 3))  # dx = w1 + w2 + w3
    >>> G = np.array([[1.0, 0.0, 0.0]])  # the gap's rate is w1
    >>> change = null_space_correction(J, G, np.array([-1.0, 0.0, 0.0]), np.array([0.0]), np.ones(3, bool))
    >>> (J @ change).round(12).tolist(), (G @ (np.array([-1.0, 0, 0]) + change)).round(5).tolist()
    ([0.0], [-0.0])
    """
    change, found = null_space_correction_kernel(*as_floats(J, G, rates, floor, free))
    return change if found else None


@compiled
def avoid_collisions_kernel(origins, axes, tip, rows, lower, upper, q, rates, G, distances, thresholds, halt,
                            escape_speed, velocity_limits, accelerations, period):
    """AvoidCollisions' tick, one compiled call: the velocity damper's floor b for each near pair, and when w
    breaks it the null-space change (null_space_correction) that keeps it, as much of it as each joint's braking
    and velocity bounds allow (the task's rates are not scaled for it: a pair the null space hardly moves, as
    the hand's own approach, is left to SlowForCollisions).  A joint on its bound is held out of the change.

    Args:
        origins, axes, tip, rows, lower, upper: the arm (Arm fields).
        q, rates: (n,) the joint angles, rad, and the rates w, rad/s.
        G, distances, thresholds: the near pairs' rows (k, n), d and d_t (k,), m.
        halt: d_h, m.  escape_speed: e v, m/s.
        velocity_limits, accelerations: (n,) the joints' limits.  period: T, s.
    Returns:
        (the rates (n,), whether they were changed).
    """
    n, k = rates.shape[0], G.shape[0]
    floor = np.empty(k)
    kept = True
    for a in range(k):
        floor[a] = escape_speed * (thresholds[a] - distances[a]) / (thresholds[a] - halt)
        closing = 0.0
        for j in range(n):
            closing += G[a, j] * rates[j]
        kept = kept and closing >= floor[a]
    if kept:
        return rates, False
    lowest, highest = braking_bounds(q, lower, upper, accelerations, period)
    free = np.empty(n)
    for j in range(n):
        lowest[j], highest[j] = max(lowest[j], -velocity_limits[j]), min(highest[j], velocity_limits[j])
        free[j] = 1.0 if lowest[j] + 1e-9 < rates[j] < highest[j] - 1e-9 else 0.0
    J = pose_and_jacobian_arrays(origins, axes, tip, rows, q)[2]
    change, found = null_space_correction_kernel(J, G, rates, floor, free)
    if not found:
        return rates, False
    share = largest_share(rates, change, lowest, highest)
    avoided = np.empty(n)
    for j in range(n):
        avoided[j] = rates[j] + share * change[j]
    return avoided, True


@compiled
def _pseudo_inverse(M: np.ndarray) -> np.ndarray:
    """M^+ of the small symmetric positive semi-definite M from its eigenvectors (eigenvalues below 1e-10 of
    the largest count as zero), as loops: numba's np.linalg needs SciPy's LAPACK."""
    values, V = symmetric_eigen_kernel(M, True)
    m, largest = len(M), max(values.max(), 0.0)
    P = np.zeros((m, m))
    for i in range(m):
        if values[i] > 1e-10 * largest:
            for r in range(m):
                for c in range(m):
                    P[r, c] += V[r, i] * V[c, i] / values[i]
    return P


@compiled
def null_space_correction_kernel(J, G, rates, floor, free):
    """null_space_correction, compiled: (the change (n,), whether there is one).  free: 1.0 or 0.0 each."""
    m, n, k = J.shape[0], J.shape[1], G.shape[0]
    Jf = np.empty((m, n))
    for r in range(m):
        for i in range(n):
            Jf[r, i] = J[r, i] * free[i]
    JJt = np.zeros((m, m))
    for r in range(m):
        for c in range(m):
            for i in range(n):
                JJt[r, c] += Jf[r, i] * Jf[c, i]
    P = _pseudo_inverse(JJt)
    PJ = np.zeros((m, n))  # P Jf
    for r in range(m):
        for i in range(n):
            for c in range(m):
                PJ[r, i] += P[r, c] * Jf[c, i]
    N = np.zeros((n, n))  # diag(free) - Jf^T P Jf
    for i in range(n):
        N[i, i] = free[i]
        for j in range(n):
            for r in range(m):
                N[i, j] -= Jf[r, i] * PJ[r, j]
    GN = np.zeros((k, n))
    closing = np.zeros(k)
    bound = np.zeros(k, np.bool_)
    for a in range(k):
        reach, own = 0.0, 0.0
        for j in range(n):
            closing[a] += G[a, j] * rates[j]
            for i in range(n):
                GN[a, j] += G[a, i] * N[i, j]
            reach += GN[a, j] * G[a, j]
            own += G[a, j] * G[a, j]
        bound[a] = closing[a] < floor[a]
        if bound[a] and not reach > STEERABLE ** 2 * own:
            return np.zeros(n), False  # the task itself closes it: no steering (module docstring)
    change, found = np.zeros(n), False
    for _ in range(ACTIVE_SET_PASSES):
        rows = np.flatnonzero(bound)
        b = len(rows)
        if b == 0:
            break
        M = np.empty((b, b))
        largest = 0.0
        for x in range(b):
            for y in range(b):
                M[x, y] = 0.0
                for j in range(n):
                    M[x, y] += GN[rows[x], j] * G[rows[y], j]
            largest = max(largest, M[x, x])
        for x in range(b):
            M[x, x] += REGULARIZATION * max(largest, 1e-12)
        lam = cholesky_solve_kernel(M, floor[rows] - closing[rows])
        if np.any(lam < 0.0):
            for x in range(b):
                if lam[x] < 0.0:
                    bound[rows[x]] = False
            continue
        change[:] = 0.0
        for x in range(b):
            for j in range(n):
                change[j] += GN[rows[x], j] * lam[x]  # N G^T lambda (N symmetric)
        found = True
        broken = False
        for a in range(k):
            after = closing[a]
            for j in range(n):
                after += G[a, j] * change[j]
            if after < floor[a] - 1e-12 and not bound[a]:
                bound[a], broken = True, True
        if not broken:
            break
    return change, found


@compiled
def collision_scale_kernel(G, rates, distances, thresholds, halt, period):
    """The share of `rates` the near pairs allow (module docstring): over the pairs they close (G w < 0), the
    smallest of sqrt((d - d_h) / (d_t - d_h)) (a constant deceleration onto the halt distance) and of the share
    that ends the period at d_h; 0 within HALT_BAND of d_h.

    Args:
        G: (k, n) the near pairs' rows (d' = G w).  rates: (n,) w.
        distances, thresholds: (k,) d and d_t, m.  halt: d_h, m.  period: s.
    Returns:
        (the share in [0, 1] (1: none closes, or all may go on), the index in the near pairs that sets it; -1
        for none).
    """
    scale, worst = 1.0, -1
    for a in range(G.shape[0]):
        closing = 0.0
        for j in range(rates.shape[0]):
            closing += G[a, j] * rates[j]
        if closing >= 0.0:
            continue  # opening: never slowed
        room = distances[a] - halt
        share = 0.0
        if room > HALT_BAND:
            share = min(math.sqrt(room / (thresholds[a] - halt)), room / (-closing * period), 1.0)
        if share < scale or worst < 0:
            scale, worst = min(share, scale), a
    return scale, worst


class SlowForCollisions:
    """Rate stage: Servo's slow-down and halt before contact (module docstring)."""

    def __init__(self, check: CollisionCheck):
        self.check = check

    def __call__(self, state: TickState, rates: np.ndarray) -> Step:
        if not rates.any():
            return Step(rates)
        near = self.check.near(state)
        if near is None:
            return Step(rates)
        s = state.settings
        scale, worst = collision_scale_kernel(near.rates, rates, near.distances, near.thresholds,
                                              s.collision_halt_distance, s.period)
        if scale >= 1.0:
            return Step(rates)
        pair = self.check.describe(near, worst)
        if scale <= 0.0:
            return Step(np.zeros_like(rates), f'halted for collision: {pair}', code=Code.HALT_FOR_COLLISION)
        return Step(rates * scale, f'slowed to {scale:.0%} for collision: {pair}', code=Code.DECELERATE_FOR_COLLISION)

    def reset(self) -> None:
        pass
