"""The goal move (eqs. 12-13): s straight-line RRL steps, then a Newton-Raphson trim."""

from dataclasses import dataclass

import numpy as np

from krpm_ros.arm import PLANAR
from krpm_ros.kinematics import Pose, clamp_parts, forward_kinematics, part_norms, pose_and_jacobian, task_error
from krpm_ros.rrl import SINGULAR_CONDITION, optimal_rrl
from krpm_ros.status import Code
from krpm_ros.weighting import FixedWeights

MAX_STEPS = 100000  # more steps than this is a mistake, not a finer path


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

    @property
    def reached(self):
        """True when the hand ended at the target within the tolerance."""
        return self.code == Code.OK

    @property
    def final_positions(self):
        """The joint angles at the end of the move."""
        return self.positions[-1]


def limit_margins(arm, positions):
    """Smallest distance of each joint to its nearer reach limit over rows of joint angles."""
    positions = np.atleast_2d(positions)
    return np.minimum(positions - arm.lower, arm.upper - positions).min(axis=0)


def path_deviation(path, start, end):
    """Largest distance of the points `path` from the segment start-end (m)."""
    d = end - start
    length2 = d @ d
    t = np.zeros(len(path)) if length2 == 0.0 else np.clip((path - start) @ d / length2, 0.0, 1.0)
    return float(np.max(np.linalg.norm(path - (start + t[:, None] * d), axis=1)))


def reach_problem(arm, target):
    """Why the hand cannot be at `target` whatever the joint angles, or None if it may be.

    Planar arms: the target must lie in the X-Z plane with its rotation about
    +Y, and the wrist (the target less the last link) within the annulus the
    other links reach.  Spatial arms: within the sum of the link offsets of
    the first joint.  Joint limits are not considered here.
    """
    p, R = target
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
        return 'target has a NaN or infinite component'
    if arm.kind == PLANAR:
        if abs(p[1]) > 1e-9 or np.abs(R[1] - (0.0, 1.0, 0.0)).max() > 1e-9:
            return 'target of a planar arm must lie in the X-Z plane and rotate about +Y only'
        lengths = [T[0, 3] for T in arm.origins[1:]] + [arm.tip[0, 3]]
        wrist = p[[0, 2]] - lengths[-1] * R[[0, 2], 0]
        r = np.linalg.norm(wrist - arm.origins[0, [0, 2], 3])
        outer = sum(lengths[:-1])
        inner = max(0.0, 2.0 * max(lengths[:-1]) - outer)
        if not inner - 1e-12 <= r <= outer + 1e-12:
            return (f'wrist point {r:.4f} m from the base, outside the reach of the inner links '
                    f'[{inner:.4f}, {outer:.4f}] m')
        return None
    r = np.linalg.norm(p - arm.origins[0, :3, 3])
    if r > arm.reach():
        return f'target {r:.4f} m from the first joint, beyond the arm reach {arm.reach():.4f} m'
    return None


def goal_move(arm, q_start, target, steps=80, weighting=FixedWeights(), tolerance=1e-9,
              max_nr_iterations=50, hard_limits=False, damping=0.0,
              singular_condition=SINGULAR_CONDITION):
    """Move the hand from its pose at q_start to `target` (eqs. 12-13).

    Delta x = x_final - x_initial (eq. 12) fixes one step length in distance
    and one in rotation, |Delta x| / s each.  Every step re-aims the
    remaining displacement, keeps those lengths, and takes
    Delta theta = [RRL] Delta x_k (eq. 13) with the weights of `weighting`
    for the current joint angles and the direction each joint last moved.
    After step s a Newton-Raphson trim, with the same weighted RRL, brings
    the hand within `tolerance` (m and rad) of the target.

    hard_limits: report Code.LIMIT_VIOLATED when any joint passes a limit
        on the way (the path is still returned, to be inspected).
    Returns a GoalMoveResult; bad arguments raise ValueError.
    """
    q = np.array(q_start, dtype=float)
    if q.shape != (arm.n,) or not np.all(np.isfinite(q)):
        raise ValueError(f'start must be {arm.n} finite joint angles (got {q_start!r})')
    if not (isinstance(steps, (int, np.integer)) and 1 <= steps <= MAX_STEPS):
        raise ValueError(f'steps must be an integer in 1..{MAX_STEPS} (got {steps!r})')
    if not (tolerance > 0.0 and max_nr_iterations >= 0):
        raise ValueError('tolerance must be > 0 and max_nr_iterations >= 0')
    target = Pose(np.asarray(target[0], dtype=float), np.asarray(target[1], dtype=float))

    start_pose = forward_kinematics(arm, q)
    positions, weights, path = [q.copy()], [], [start_pose]

    def result(code, message, nr_iterations=0, errors=(np.inf, np.inf)):
        rows = np.array(positions)
        hand = np.array([p.position for p in path])
        return GoalMoveResult(
            code=code, message=message, positions=rows, weights=np.array(weights).reshape(-1, arm.n),
            hand_path=hand, hand_rotations=np.array([p.rotation for p in path]),
            steps=min(len(rows) - 1 - nr_iterations, steps), nr_iterations=nr_iterations,
            position_error=errors[0], orientation_error=errors[1],
            max_path_deviation=path_deviation(hand, start_pose.position, target.position),
            limit_margins=limit_margins(arm, rows))

    problem = reach_problem(arm, target)
    if problem:
        return result(Code.OUT_OF_REACH, f'target out of reach: {problem}')

    step_lengths = [length / steps for length in part_norms(arm, task_error(arm, start_pose, target))]
    direction = np.zeros(arm.n)

    def advance(J, dx):
        A = weighting.weights(q, direction, arm.lower, arm.upper)
        solution = optimal_rrl(J, dx, A, damping, singular_condition)
        if solution.singular and damping == 0.0:
            return solution
        q[:] += solution.rates
        direction[:] = np.sign(solution.rates)
        positions.append(q.copy())
        weights.append(A)
        return solution

    pose, J = pose_and_jacobian(arm, q)
    for k in range(steps):
        solution = advance(J, clamp_parts(arm, task_error(arm, pose, target), *step_lengths))
        if solution.singular and damping == 0.0:
            return result(Code.SINGULAR, f'singular at step {k + 1} of {steps}: condition of J A^-1 J^T '
                                         f'{solution.condition:.3g} > {singular_condition:.3g}')
        pose, J = pose_and_jacobian(arm, q)
        path.append(pose)

    iteration = 0
    while True:
        dx = task_error(arm, pose, target)
        errors = part_norms(arm, dx)
        if max(errors) <= tolerance or iteration == max_nr_iterations:
            break
        solution = advance(J, dx)
        if solution.singular and damping == 0.0:
            return result(Code.SINGULAR, f'singular in the Newton-Raphson trim (iteration {iteration + 1})',
                          iteration, errors)
        iteration += 1
        pose, J = pose_and_jacobian(arm, q)
        path.append(pose)

    if max(errors) > tolerance:
        return result(Code.NOT_CONVERGED,
                      f'Newton-Raphson trim did not converge in {max_nr_iterations} iterations: '
                      f'errors {errors[0]:.3g} m, {errors[1]:.3g} rad > {tolerance:.3g}', iteration, errors)
    done = result(Code.OK, f'reached in {steps} steps and {iteration} Newton-Raphson iterations',
                  iteration, errors)
    if hard_limits and np.any(done.limit_margins < 0.0):
        worst = int(np.argmin(done.limit_margins))
        done.code = Code.LIMIT_VIOLATED
        done.message = (f'joint {arm.joint_names[worst]} passes its reach limit by '
                        f'{np.degrees(-done.limit_margins[worst]):.2f} deg')
    return done
