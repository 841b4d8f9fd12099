"""The goal move (eqs. 12-13): s straight-line RRL steps, then a Newton-Raphson trim."""

from dataclasses import dataclass, replace
from functools import partial
from typing import Callable, Optional, Sequence

import numpy as np

from krpm_ros.core.arm import PLANAR, Arm
from krpm_ros.core.ik import limited_ik, lm_step_kernel
from krpm_ros.core.kernels import LOWER, ROWS, TRANSLATION_DIM, UPPER, as_floats, compiled
from krpm_ros.core.kinematics import (Pose, clamp_parts_kernel, forward_kinematics, hand_errors, part_norms_kernel,
                                      pose_and_jacobian_kernel, task_error_kernel)
from krpm_ros.core.rrl import SINGULAR_CONDITION, null_space_motion_kernel, optimal_rrl_kernel
from krpm_ros.core.status import Code
from krpm_ros.core.weighting import (KERNEL_GRADIENT_PROJECTION, FixedWeights, Weighting, algorithm_weights,
                                     null_space_preference)

MAX_STEPS = 100000  # more steps than this is a mistake, not a finer path
FALLBACKS = ('none', 'joint_space')
# The joint-space fallback around obstacles: joint goals (IK solutions from other seeds) to try, and via
# points (random joint angles about the middle of the line, within VIA_SPREAD of the joints' ranges) per goal
CLEAR_GOALS, VIA_POINTS, VIA_SPREAD = 4, 40, 0.5
# A contact check of a joint path (collision.path_contact bound to a scene): (rows) -> None, or (the row the
# contact comes at, the pair in words, its distance m)
Contact = Callable[[np.ndarray], Optional[tuple]]


@dataclass
class GoalMoveResult:
    """What a goal move did.

    code: Code.OK when the hand reached the target within the tolerance.
    message: what happened, for a user.
    positions: (k, n) joint angles, the start then one row per step and per NR iteration.
    weights: (k - 1, n) the diagonal of A used for each row after the first.
    hand_path: (k, 3) hand positions of each row.
    hand_rotations: (k, 3, 3) hand rotations of each row.
    steps: the s straight-line steps taken.
    nr_iterations: Newton-Raphson iterations of the trim.
    position_error, orientation_error: final distance (m) and rotation angle (rad) to the target.
    max_path_deviation: largest distance (m) of the hand path from the straight line.
    limit_margins: (n,) smallest distance of each joint to its nearer limit over the path (< 0: passed).
    strategy: 'straight_line' (eqs. 12-13 and the trim) or 'joint_space' (the fallback; A = I in `weights`).
    task_axes: the controlled task axes the target was reached in (Arm.task_axes; empty: all).
    """

    code: Code
    message: str
    positions: np.ndarray
    weights: np.ndarray
    hand_path: np.ndarray
    hand_rotations: np.ndarray
    steps: int = 0
    nr_iterations: int = 0
    position_error: float = np.inf
    orientation_error: float = np.inf
    max_path_deviation: float = 0.0
    limit_margins: np.ndarray = None
    strategy: str = 'straight_line'
    task_axes: tuple = ()

    @property
    def reached(self) -> bool:
        """True when the hand ended at the target within the tolerance."""
        return self.code == Code.OK

    @property
    def final_positions(self) -> np.ndarray:
        """The joint angles (n,) at the end of the move."""
        return self.positions[-1]

    @property
    def final_pose(self) -> Pose:
        """The hand pose at the end of the move."""
        return Pose(self.hand_path[-1], self.hand_rotations[-1])


def limit_margins(arm: Arm, positions: np.ndarray) -> np.ndarray:
    """Smallest distance of each joint to its nearer reach limit over rows of joint angles.

    Args:
        arm: the arm (its reach limits).
        positions: (k, n) or (n,) joint angles, rad.

    Returns:
        (n,) min over the rows of min(q_i - lower_i, upper_i - q_i), rad; < 0 where a joint passed a limit.
    """
    return limit_margins_kernel(np.ascontiguousarray(positions, dtype=float).reshape(-1, arm.n), arm.lower, arm.upper)


@compiled
def limit_margins_kernel(rows: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """limit_margins of (k, n) rows (compiled: the servo asks for them every control period)."""
    margins = np.full(rows.shape[1], np.inf)
    for row in rows:
        for i in range(row.shape[0]):
            # np.minimum, not min: a NaN angle gives a NaN margin (never one that passes a >= 0 check)
            margins[i] = np.minimum(np.minimum(margins[i], row[i] - lower[i]), upper[i] - row[i])
    return margins


def path_deviation(path: np.ndarray, start: np.ndarray, end: np.ndarray) -> float:
    """Largest distance of the points `path` from the segment start-end: how straight a hand path is.

    Args:
        path: (k, 3) hand positions, m.
        start, end: (3,) the segment's ends.

    Returns:
        The largest distance, m.
    """
    d = end - start
    length2 = d @ d
    t = np.zeros(len(path)) if length2 == 0.0 else np.clip((path - start) @ d / length2, 0.0, 1.0)
    return float(np.max(np.linalg.norm(path - (start + t[:, None] * d), axis=1)))


# Rounding allowed past a reach bound: FK-generated targets at full stretch land up to ~1e-16 m outside it.
REACH_ROUNDING = 1e-12  # m


def _outside(what: str, distance: float, reach_of: str, inner: float, outer: float) -> Optional[str]:
    """The reach message when `distance` is outside [inner, outer] by more than REACH_ROUNDING, else None.

    Printed with 15 significant digits and the gap, so that 4 + 1e-9 m never reads as "4.0000 m".
    """
    gap = max(inner - distance, distance - outer)
    if gap <= REACH_ROUNDING:
        return None
    return f'{what} {distance:.15g} m, {gap:.3g} m outside the reach of {reach_of} [{inner:.15g}, {outer:.15g}] m'


def reach_problem(arm: Arm, target: Pose) -> Optional[str]:
    """Why the hand cannot be at `target` whatever the joint angles, or None if it may be.

    Planar arms: the target must lie in the X-Z plane with its rotation about
    +Y, and the wrist (the target less the last link) within the annulus the
    other links reach.  Spatial arms: within the sum of the link offsets of
    the first joint.  Both allow REACH_ROUNDING past a bound.  Joint limits are
    not considered here.

    Args:
        arm: the arm.
        target: the hand pose asked for.

    Returns:
        The reason, for a user, or None.
    """
    p, R = target
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
        return 'target has a NaN or infinite component'
    if arm.kind == PLANAR:
        if abs(p[1]) > 1e-9 or np.abs(R[1] - (0.0, 1.0, 0.0)).max() > 1e-9:
            return 'target of a planar arm must lie in the X-Z plane and rotate about +Y only'
        lengths = [T[0, 3] for T in arm.origins[1:]] + [arm.tip[0, 3]]
        wrist = p[[0, 2]] - lengths[-1] * R[[0, 2], 0]
        outer = sum(lengths[:-1])
        return _outside('wrist point (the target less the last link) from the base:',
                        float(np.linalg.norm(wrist - arm.origins[0, [0, 2], 3])), 'the inner links',
                        max(0.0, 2.0 * max(lengths[:-1]) - outer), outer)
    return _outside('target from the first joint:', float(np.linalg.norm(p - arm.origins[0, :3, 3])),
                    'the arm', 0.0, arm.reach())


@compiled
def _straight_line_and_trim(arm, weighting, q_start, target_position, target_rotation, steps, step_lengths,
                            tolerance, max_nr_iterations, damping, singular_condition):
    """The loop of goal_move, compiled: every row's joints, weights, hand position and rotation;
    then whether it stopped singular, the last condition number, NR iterations and final errors."""
    lower, upper = arm[LOWER], arm[UPPER]
    n, cap = len(q_start), steps + max_nr_iterations + 1
    positions, weights = np.empty((cap, n)), np.empty((cap - 1, n))
    hand, rotations = np.empty((cap, 3)), np.empty((cap, 3, 3))
    q, direction = q_start.copy(), np.zeros(n)
    position, rotation, J = pose_and_jacobian_kernel(arm, q)
    positions[0], hand[0], rotations[0] = q, position, rotation
    rows_done, iteration, condition, singular = 1, 0, 1.0, False
    errors = (np.inf, np.inf)
    for step in range(cap):
        dx = task_error_kernel(position, rotation, target_position, target_rotation, arm[ROWS])
        trimming = step >= steps
        if trimming:  # Newton-Raphson: the whole remaining error
            errors = part_norms_kernel(dx, arm[TRANSLATION_DIM])
            if max(errors) <= tolerance or iteration == max_nr_iterations:
                break
        else:  # eq. 13: one straight-line step of the fixed lengths, re-aimed
            dx = clamp_parts_kernel(dx, arm[TRANSLATION_DIM], step_lengths[0], step_lengths[1])
        A = algorithm_weights(weighting, q, direction, lower, upper)
        rates, condition, singular = optimal_rrl_kernel(J, dx, A, damping, singular_condition)
        if trimming and (singular or damping > 0.0):
            # near a singular solution (e.g. full stretch): Levenberg-Marquardt, whose damping vanishes
            # with the error, instead of stopping (undamped) or stalling (fixed damping) short of it
            rates, singular = lm_step_kernel(J, dx, A, 0.0), False
        elif singular and damping == 0.0:
            break
        elif weighting[0] == KERNEL_GRADIENT_PROJECTION and not (trimming or singular):
            # gradient projection's null-space motion, spread over the s steps (none in the trim, which
            # must converge to the target)
            rates += null_space_motion_kernel(J, A, null_space_preference(weighting, q, lower, upper, True) / steps)
        q += rates
        direction = np.sign(rates)
        position, rotation, J = pose_and_jacobian_kernel(arm, q)
        positions[rows_done], weights[rows_done - 1] = q, A
        hand[rows_done], rotations[rows_done] = position, rotation
        rows_done += 1
        iteration += trimming
    return (positions[:rows_done], weights[:rows_done - 1], hand[:rows_done], rotations[:rows_done],
            singular and damping == 0.0, condition, iteration, errors)


def goal_move(arm: Arm, q_start: Sequence[float], target: Pose, steps: int = 80,
              weighting: Weighting = FixedWeights(), tolerance: float = 1e-9, max_nr_iterations: int = 50,
              hard_limits: bool = False, damping: float = 0.0, singular_condition: float = SINGULAR_CONDITION,
              fallback: str = 'none', contact: Contact | None = None) -> GoalMoveResult:
    """Move the hand from its pose at q_start to `target` (eqs. 12-13).

    Eq. 12: Delta x = x_final - x_initial fixes one step length in distance
    and one in rotation, |Delta x_lin| / s and |Delta x_rot| / s.  Eq. 13, at
    every step k < s: Delta x_k = the remaining displacement to the target,
    each part cut to its step length, and Delta theta_k = [RRL] Delta x_k
    with the weights of `weighting` for the current joint angles and the
    direction each joint last moved.  After step s, a Newton-Raphson trim:
    Delta theta = [RRL] Delta x with the whole remaining error, until both
    parts are within `tolerance` (m and rad).  Where J A^-1 J^T is singular
    in the trim (a target at full stretch), or with `damping`, the trim step
    is Levenberg-Marquardt with adaptive damping instead
    (krpm_ros.core.ik.lm_step_kernel), which reaches a singular solution
    where the paper's step stops and a fixed damping stalls short of it.

    Args:
        arm: the arm.
        q_start: (n,) start joint angles, rad.
        target: the hand pose to reach, in the base frame.
        steps: s, the straight-line steps (1..MAX_STEPS); the paper: 10 "reasonably straight", 80 "very good".
        weighting: the reach-avoidance algorithm of A.
        tolerance: the trim's end, m and rad.
        max_nr_iterations: the trim's most iterations.
        hard_limits: report Code.LIMIT_VIOLATED when any joint passes a limit
            on the way (the path is still returned, to be inspected).
        damping, singular_condition: as in krpm_ros.core.rrl.optimal_rrl, for the straight-line
            steps (the trim with damping takes the adaptive damping instead).
        fallback: 'none' (the paper), or 'joint_space': when the straight line
            ends SINGULAR, NOT_CONVERGED, LIMIT_VIOLATED or IN_COLLISION, search joint
            angles inside the limits that reach the target (krpm_ros.core.ik) and move
            to them along a straight line in joint space (with `contact`, a path that
            makes none: see _joint_space); `strategy` of the result says which path it
            is, its message why.
        contact: the collision check of a joint path, or None for none: a path it finds a contact
            on ends IN_COLLISION.

    Returns:
        GoalMoveResult: code, message, every row of joint angles and hand poses, errors.

    Raises:
        ValueError: bad arguments.
    """
    q = np.array(q_start, dtype=float)
    if q.shape != (arm.n,) or not np.all(np.isfinite(q)):
        raise ValueError(f'start must be {arm.n} finite joint angles (got {q_start!r})')
    if not (isinstance(steps, (int, np.integer)) and 1 <= steps <= MAX_STEPS):
        raise ValueError(f'steps must be an integer in 1..{MAX_STEPS} (got {steps!r})')
    if not (tolerance > 0.0 and max_nr_iterations >= 0):
        raise ValueError('tolerance must be > 0 and max_nr_iterations >= 0')
    if fallback not in FALLBACKS:
        raise ValueError(f"unknown fallback '{fallback}': use one of {', '.join(FALLBACKS)}")
    target = Pose(np.asarray(target[0], dtype=float), np.asarray(target[1], dtype=float))

    start_pose = forward_kinematics(arm, q)
    problem = reach_problem(arm, target)
    if problem:
        moved = GoalMoveResult(Code.OUT_OF_REACH, f'target out of reach: {problem}', q[None], np.empty((0, arm.n)),
                               start_pose.position[None], start_pose.rotation[None])
    else:
        moved = _straight_line(arm, q, target, steps, weighting, tolerance, max_nr_iterations, hard_limits,
                               damping, singular_condition, start_pose)
        if moved.code == Code.OK:
            moved = _collision_checked(moved, contact)
        if moved.code != Code.OK and fallback == 'joint_space':
            moved = _joint_space(arm, q, target, steps, weighting, tolerance, moved, contact)
    return _measured(arm, moved, start_pose.position, target.position)


def _collision_checked(moved: GoalMoveResult, contact: Contact | None) -> GoalMoveResult:
    """The move, or IN_COLLISION when `contact` finds one on its path."""
    found = None if contact is None else contact(moved.positions)
    if found is None:
        return moved
    row, pair, distance = found
    return replace(moved, code=Code.IN_COLLISION,
                   message=f'the plan passes {pair} at {1e3 * distance:.1f} mm (< collision_halt_distance) by row '
                           f'{row} of {len(moved.positions) - 1}: not executed')


def joint_move(arm: Arm, q_start: Sequence[float], q_goal: Sequence[float], steps: int = 80,
               contact: Contact | None = None) -> GoalMoveResult:
    """Move the joints from q_start to q_goal along a straight line in joint space, in s even steps (a
    joint-space goal: the hand goes where the joints take it, not along a straight line).

    Args:
        arm: the arm.
        q_start, q_goal: (n,) joint angles, rad; q_goal inside the reach limits (then the whole line is).
        steps: s, the steps (1..MAX_STEPS).
        contact: the collision check of the path (None: none); a contact makes it IN_COLLISION.
    Returns:
        GoalMoveResult, strategy 'joint_space', its errors those of the hand to the goal's pose (0).

    Raises:
        ValueError: bad arguments (a goal outside the reach limits among them).

    Example: the paper's arm from its start angles to 30 deg more at joint 1, in 4 steps.

    >>> from krpm_ros.core.arm_file import load_arm, find_arm_file
    >>> arm = load_arm(find_arm_file('krpm4.yaml'))
    >>> goal = arm.default_positions + np.radians([30.0, 0.0, 0.0, 0.0])
    >>> moved = joint_move(arm, arm.default_positions, goal, 4)
    >>> print(moved.code.name, moved.steps, np.round(np.degrees(moved.positions[:, 0] - moved.positions[0, 0]), 1))
    OK 4 [ 0.   7.5 15.  22.5 30. ]
    """
    q, goal = np.array(q_start, dtype=float), np.array(q_goal, dtype=float)
    for name, angles in (('start', q), ('goal', goal)):
        if angles.shape != (arm.n,) or not np.all(np.isfinite(angles)):
            raise ValueError(f'{name} must be {arm.n} finite joint angles (got {angles.tolist()})')
    if not (isinstance(steps, (int, np.integer)) and 1 <= steps <= MAX_STEPS):
        raise ValueError(f'steps must be an integer in 1..{MAX_STEPS} (got {steps!r})')
    outside = [name for name, angle, low, high in zip(arm.joint_names, goal, arm.lower, arm.upper)
               if not low <= angle <= high]
    if outside:
        raise ValueError(f'goal {goal.tolist()}: {", ".join(outside)} outside the reach limits')
    rows, hand, rotations = _joint_line(arm.layout, q, goal, steps)
    moved = GoalMoveResult(Code.OK, f'moved to the joint goal in {steps} steps in joint space', rows,
                           np.ones((steps, arm.n)), hand, rotations, position_error=0.0, orientation_error=0.0,
                           strategy='joint_space')
    return _measured(arm, _collision_checked(moved, contact), hand[0], hand[-1])


def _measured(arm, moved, start, end):
    """A move with what every path is measured by, in one place (the paths give their rows and errors): its
    steps, the largest deviation of the hand from the straight line start-end, the joints' limit margins."""
    return replace(moved, steps=len(moved.positions) - 1 - moved.nr_iterations,
                   max_path_deviation=path_deviation(moved.hand_path, start, end),
                   limit_margins=limit_margins(arm, moved.positions), task_axes=arm.task_axes)


def _straight_line(arm, q, target, steps, weighting, tolerance, max_nr_iterations, hard_limits, damping,
                   singular_condition, start_pose):
    """The paper's goal move: eqs. 12-13 and the NR trim, with its failure codes."""
    step_lengths = np.array(hand_errors(arm, start_pose, target)) / steps
    rows, weights, hand, rotations, singular, condition, iteration, errors = _straight_line_and_trim(
        arm.layout, weighting.kernel, q, *as_floats(*target), steps, step_lengths, float(tolerance),
        int(max_nr_iterations), float(damping), float(singular_condition))
    done = partial(GoalMoveResult, positions=rows, weights=weights, hand_path=hand, hand_rotations=rotations,
                   nr_iterations=iteration, position_error=errors[0], orientation_error=errors[1])
    if singular:
        where = (f'in the Newton-Raphson trim (iteration {iteration + 1})' if len(rows) - 1 >= steps
                 else f'at step {len(rows)} of {steps}')
        return done(Code.SINGULAR, f'singular {where}: condition of J A^-1 J^T {condition:.3g} > '
                                   f'{singular_condition:.3g}')
    if max(errors) > tolerance:
        return done(Code.NOT_CONVERGED,
                    f'Newton-Raphson trim did not converge in {max_nr_iterations} iterations: '
                    f'errors {errors[0]:.3g} m, {errors[1]:.3g} rad > {tolerance:.3g}')
    if hard_limits:
        margins = limit_margins(arm, rows)
        if np.any(margins < 0.0):
            worst = int(np.argmin(margins))
            return done(Code.LIMIT_VIOLATED, f'joint {arm.joint_names[worst]} passes its reach limit by '
                                             f'{np.degrees(-margins[worst]):.2f} deg')
    return done(Code.OK, f'reached in {steps} steps and {iteration} Newton-Raphson iterations')


def _joint_space(arm, q, target, steps, weighting, tolerance, line, contact=None):
    """The fallback: a straight line in joint space to joint angles inside the limits, or `line` with the
    reason when no such joint angles are found.

    With `contact`, the path must make none: the line to the first goal found; else, for each of up to
    CLEAR_GOALS goals (IK solutions from other random seeds: a redundant arm reaches the target in many
    postures), two lines through one of VIA_POINTS random joint angles about the middle of the line (a
    one-via-point search of the joint space, as a sampling planner's first step).  The first free path is
    taken; `line`, IN_COLLISION with the reason, when none is.
    """
    q_goal, searches, iterations = _limited_goal(arm, target, [line.positions[-1], q], weighting, tolerance, 0)
    if q_goal is None:
        return replace(line, message=f'{line.message}; joint-space fallback: no joint angles inside the '
                                     f'limits found ({searches} searches)')
    path, how = _lines(arm, [q, q_goal], [steps]), 'a straight line'
    if contact is not None and contact(path[0]) is not None:
        path, how = _around_obstacles(arm, q, q_goal, target, steps, weighting, tolerance, contact)
        if path is None:
            return replace(line, code=Code.IN_COLLISION, message=f'{line.message}; joint-space fallback: {how}')
    rows, hand, rotations = path
    position_error, orientation_error = hand_errors(arm, Pose(hand[-1], rotations[-1]), target)
    return GoalMoveResult(
        Code.OK, f'{line.message}; moved in joint space instead, to joint angles inside the limits (search '
                 f'{searches}, {iterations} Levenberg-Marquardt iterations) along {how}: the hand path is not '
                 'straight', rows, np.ones((len(rows) - 1, arm.n)), hand, rotations, position_error=position_error,
        orientation_error=orientation_error, strategy='joint_space')


def _limited_goal(arm, target, seeds, weighting, tolerance, seed):
    """limited_ik with the request's weighting, then with A = I: (q or None, searches, iterations)."""
    q_goal, searches, iterations = limited_ik(arm, target, seeds, weighting, tolerance, seed=seed)
    if q_goal is None and weighting != FixedWeights():
        # The weights grow toward the limits and hold the search off the solutions close to one, which are
        # what is left of a target that needs a joint near its limit (on Tiago and Baxter 6 of 1000 random
        # targets): A = I finds them, in 4-85 seeds there
        q_goal, more, more_iterations = limited_ik(arm, target, seeds, FixedWeights(), tolerance, seed=seed)
        searches, iterations = searches + more, iterations + more_iterations
    return q_goal, searches, iterations


def _around_obstacles(arm, q, q_goal, target, steps, weighting, tolerance, contact):
    """A joint path from q to a goal at `target` that `contact` finds free: ((rows, hand, rotations), how), or
    (None, why)."""
    rng = np.random.default_rng(0)  # reproducible: the same request plans the same path
    low, high = arm.search_limits()
    first, second = max(1, steps // 2), max(1, steps - steps // 2)
    for attempt in range(CLEAR_GOALS):
        if attempt:
            q_goal = _limited_goal(arm, target, [], weighting, tolerance, attempt)[0]
            if q_goal is None:
                continue
            path = _lines(arm, [q, q_goal], [steps])
            if contact(path[0]) is None:
                return path, 'a straight line to another posture'
        middle = 0.5 * (q + q_goal)
        for _ in range(VIA_POINTS):
            via = np.clip(middle + rng.uniform(-VIA_SPREAD, VIA_SPREAD, arm.n) * (high - low) / 2, low, high)
            path = _lines(arm, [q, via, q_goal], [first, second])
            if contact(path[0]) is None:
                return path, 'two straight lines through a via point'
    return None, (f'no collision-free path found ({CLEAR_GOALS} postures at the target, {VIA_POINTS} via points '
                  'each)')


def _lines(arm, points, steps):
    """Straight lines in joint space through `points` (joint angles), steps[i] rows each after the first:
    (rows, hand positions, hand rotations) of them all."""
    pieces = [_joint_line(arm.layout, a, b, k) for a, b, k in zip(points[:-1], points[1:], steps)]
    return tuple(np.concatenate([piece[i] if k == 0 else piece[i][1:] for k, piece in enumerate(pieces)])
                 for i in range(3))


@compiled
def _joint_line(arm, q_start, q_goal, steps):
    """steps + 1 rows evenly from q_start to q_goal, convex combinations (inside the limits when both
    ends are), with the hand position and rotation of each."""
    rows, hand, rotations = np.empty((steps + 1, len(q_start))), np.empty((steps + 1, 3)), np.empty((steps + 1, 3, 3))
    for k in range(steps + 1):
        t = k / steps
        rows[k] = (1.0 - t) * q_start + t * q_goal
        hand[k], rotations[k], _ = pose_and_jacobian_kernel(arm, rows[k])
    return rows, hand, rotations
