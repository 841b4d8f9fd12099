"""The optimal resolved rate law (eq. 8): w = A^-1 J^T (J A^-1 J^T)^-1 v, and one step of it at q."""

from typing import NamedTuple, Optional, Sequence

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.hard_limits import braking_bounds, largest_share, scale_to_limits, within_bounds
from krpm_ros.core.kernels import LOWER, UPPER, as_floats, compiled
from krpm_ros.core.kinematics import pose_and_jacobian_kernel
from krpm_ros.core.objectives import NullSpaceObjectives, objective_motion
from krpm_ros.core.weighting import KERNEL_GRADIENT_PROJECTION, Weighting, algorithm_weights, null_space_preference


# Largest condition number of J A^-1 J^T accepted before a step is called
# singular.  It is the square of the singular-value ratio of J A^-1/2.  On the
# paper's arm the condition is about 110 / d^2 at a distance d (rad) from the
# stretched-out singularity, so 1e8 stops it about 1e-3 rad out; on the Panda
# 2000 random configurations with random weights 1..100 all stayed below
# 5e7 (median 1e3): the threshold marks true singularities, not weighting.
SINGULAR_CONDITION = 1e8


class RateSolution(NamedTuple):
    """Result of the RRL.

    rates: joint rates w (n,), zero when singular and undamped.
    condition: condition number of J A^-1 J^T (inf when it is not invertible).
    singular: condition above the threshold.
    share: of the task velocity the rates do (below 1 when hard limits allow no more: rrl_step).
    held: (n,) bool, the joints held on a hard limit's bound; None when the bounds changed nothing.
    """

    rates: np.ndarray
    condition: float
    singular: bool
    share: float = 1.0
    held: np.ndarray | None = None


@compiled
def symmetric_eigen_kernel(M: np.ndarray, vectors: bool) -> tuple:
    """The eigenvalues (and eigenvectors) of the small symmetric positive semi-definite M.

    Cyclic Jacobi rotations until every off-diagonal entry is below 1e-15 of the
    geometric mean of its diagonal pair, which for such matrices gives the
    eigenvalues, the smallest too, to high relative accuracy (Demmel & Veselic,
    1992); as loops, because at m <= 6 np.linalg.eigvalsh's call overhead
    exceeds the arithmetic (bench/core_bench.py times the step).

    Args:
        M: (m, m) float array, symmetric positive semi-definite (J A^-1 J^T).
        vectors: whether to accumulate the eigenvectors (the RRL's step needs only the values).
    Returns:
        ((m,) the eigenvalues, (m, m) V with M = V diag(values) V^T; the identity without `vectors`).
    """
    A = M.copy()
    m = len(A)
    V = np.eye(m)
    for _ in range(30):  # quadratic convergence: 3-7 sweeps in practice
        rotated = False
        for p in range(m - 1):
            for q in range(p + 1, m):
                apq = A[p, q]
                if abs(apq) <= 1e-15 * np.sqrt(abs(A[p, p] * A[q, q])):
                    continue
                rotated = True
                theta = (A[q, q] - A[p, p]) / (2.0 * apq)
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                A[p, p] -= t * apq
                A[q, q] += t * apq
                A[p, q] = A[q, p] = 0.0
                for k in range(m):
                    if k != p and k != q:
                        akp, akq = A[k, p], A[k, q]
                        A[k, p] = A[p, k] = c * akp - s * akq
                        A[k, q] = A[q, k] = s * akp + c * akq
                    if vectors:
                        vkp, vkq = V[k, p], V[k, q]
                        V[k, p], V[k, q] = c * vkp - s * vkq, s * vkp + c * vkq
        if not rotated:
            break
    values = np.empty(m)
    for i in range(m):
        values[i] = A[i, i]
    return values, V


@compiled
def extreme_eigenvalues(M: np.ndarray) -> tuple:
    """The smallest and largest eigenvalue of the small symmetric positive semi-definite M
    (symmetric_eigen_kernel).

    Args:
        M: (m, m) float array, symmetric positive semi-definite (J A^-1 J^T).

    Returns:
        (lowest, highest): its smallest and largest eigenvalue.
    """
    values, _ = symmetric_eigen_kernel(M, False)
    return values.min(), values.max()


@compiled
def cholesky_solve_kernel(M, v):
    """M^-1 v for the small symmetric positive definite M, by its Cholesky factor M = L L^T.

    As loops: numba's np.linalg calls LAPACK through SciPy, whose per-call
    overhead is larger than the whole arithmetic at m <= 6.
    """
    m = len(v)
    L = np.zeros((m, m))
    for j in range(m):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, m):
            e = M[i, j]
            for k in range(j):
                e -= L[i, k] * L[j, k]
            L[i, j] = e / L[j, j]
    y = np.empty(m)
    for i in range(m):  # L y = v
        y[i] = v[i]
        for k in range(i):
            y[i] -= L[i, k] * y[k]
        y[i] /= L[i, i]
    for i in range(m - 1, -1, -1):  # L^T x = y
        for k in range(i + 1, m):
            y[i] -= L[k, i] * y[k]
        y[i] /= L[i, i]
    return y


@compiled
def _weighted_gram(J, weights):
    """A^-1 J^T (n, m) and J A^-1 J^T (m, m) for the diagonal A = diag(weights).

    As loops: numba's @ calls BLAS, slow at this size.
    """
    m, n = J.shape
    A_inv_JT = np.empty((n, m))
    for i in range(n):
        A_inv_JT[i] = J[:, i] / weights[i]
    M = np.zeros((m, m))
    for r in range(m):
        for c in range(r + 1):
            for i in range(n):
                M[r, c] += J[r, i] * A_inv_JT[i, c]
            M[c, r] = M[r, c]
    return A_inv_JT, M


@compiled
def _solved_rates(A_inv_JT, M, v):
    """w = A^-1 J^T M^-1 v, the right-hand side of eq. 8 for M = J A^-1 J^T (+ damping)."""
    y = cholesky_solve_kernel(M, v)
    n, m = A_inv_JT.shape
    rates = np.zeros(n)
    for i in range(n):
        for r in range(m):
            rates[i] += A_inv_JT[i, r] * y[r]
    return rates


@compiled
def optimal_rrl_kernel(J: np.ndarray, v: np.ndarray, weights: np.ndarray, damping: float,
                       singular_condition: float) -> tuple:
    """optimal_rrl (eq. 8) on contiguous float arrays, for other kernels.

    Returns:
        (rates, condition, singular): the fields of a RateSolution.
    """
    A_inv_JT, M = _weighted_gram(J, weights)
    lowest, highest = extreme_eigenvalues(M)
    condition = highest / lowest if lowest > 0.0 else np.inf
    singular = not condition <= singular_condition
    if damping > 0.0:
        M += damping * damping * np.eye(len(v))
    elif singular:
        return np.zeros(J.shape[1]), condition, True
    return _solved_rates(A_inv_JT, M, v), condition, singular


@compiled
def bounded_rrl_kernel(J: np.ndarray, v: np.ndarray, weights: np.ndarray, damping: float, singular_condition: float,
                       lowest: np.ndarray, highest: np.ndarray) -> tuple:
    """Eq. 8 under hard bounds on the joint rates, lowest_i <= w_i <= highest_i (each holding 0): the joint
    that passes its bound first leaves the solution, held on its bound, and eq. 8 is solved for the others
    and what the held ones leave of v, until all keep their bounds; when too few joints are left for the
    whole of v, the largest share s of it that every bound allows.

    The saturation in the null space (SNS) of Flacco, De Luca & Khatib (2012), with eq. 8's weights A: with
    the joints H held at rates w_H, and J_F the columns of the free ones (those of H zero),

        w(s) = w_H + A^-1 J_F^T (J_F A^-1 J_F^T)^-1 (s v - J w_H),   s in [0, 1],

    so J w(s) = s v.  Each pass holds the joint whose bound allows the smallest s; the result is the pass
    with the largest s, and s = 1 (all of v) ends the search.  Held joints do no part of the task: this is
    what a redundant arm can do that a uniform slow-down cannot.

    Args:
        J: (m, n) task Jacobian.
        v: (m,) task velocity.
        weights: (n,) the diagonal of A.
        damping, singular_condition: as optimal_rrl_kernel's; the search ends when the joints left are
            singular for the task (damping applies to the first pass only: with joints held, damped least
            squares would trade one task axis for another, and the hand would drift).
        lowest, highest: (n,) the rate bounds (hard_limits.braking_bounds), lowest <= 0 <= highest.
    Returns:
        (rates (n,), condition of the first pass, share s of v done, held (n,) bool: the joints held on a bound).
    """
    m, n = J.shape
    free_columns = J.copy()
    held = np.zeros(n, dtype=np.bool_)
    held_rates = np.zeros(n)
    best, best_share, best_held = np.zeros(n), 0.0, held.copy()  # at rest: always within the bounds
    first_condition = np.inf
    for attempt in range(n):
        left = np.zeros(m)  # -J w_H: what the held joints do of the task, undone by the free ones
        for r in range(m):
            for i in range(n):
                left[r] -= J[r, i] * held_rates[i]
        at_rest, condition, singular = optimal_rrl_kernel(free_columns, left, weights, damping, singular_condition)
        whole, _, _ = optimal_rrl_kernel(free_columns, v + left, weights, damping, singular_condition)
        if attempt == 0:
            first_condition = condition
        if singular and (damping == 0.0 or attempt > 0):
            break  # the joints left cannot do the task: damped, they would do another one (the hand drifts)
        at_rest += held_rates  # w(0)
        whole += held_rates  # w(1)
        share, critical, start_within = np.inf, -1, True  # critical: the joint whose bound allows least of v
        for i in range(n):
            if not (lowest[i] - 1e-12 <= at_rest[i] <= highest[i] + 1e-12):
                start_within = False
            if lowest[i] - 1e-12 <= whole[i] <= highest[i] + 1e-12:
                continue
            bound, change = (highest[i] if whole[i] > highest[i] else lowest[i]), whole[i] - at_rest[i]
            allowed = (bound - at_rest[i]) / change if change != 0.0 else -np.inf
            if allowed < share:
                share, critical = allowed, i
        if critical < 0:  # all of v within every bound
            return whole, first_condition, _share_done(J, whole, v), held
        if start_within and share > best_share:
            best, best_share, best_held = at_rest + share * (whole - at_rest), share, held.copy()
        held[critical] = True
        held_rates[critical] = highest[critical] if whole[critical] > highest[critical] else lowest[critical]
        free_columns[:, critical] = 0.0
    return best, first_condition, _share_done(J, best, v), best_held


@compiled
def _share_done(J, rates, v):
    """(J w) . v / |v|^2: the share of the task velocity v that the rates do (damped: not exactly s)."""
    done, asked = 0.0, 0.0
    for r in range(J.shape[0]):
        row = 0.0
        for i in range(J.shape[1]):
            row += J[r, i] * rates[i]
        done += row * v[r]
        asked += v[r] * v[r]
    return done / max(asked, 1e-300)


@compiled
def damped_rrl_kernel(J: np.ndarray, v: np.ndarray, weights: np.ndarray, damping: float) -> np.ndarray:
    """Eq. 8 with damping > 0, w = A^-1 J^T (J A^-1 J^T + damping^2 I)^-1 v, without the condition
    number (its eigenvalues cost more than the solve): for iterations that need only the rates.

    Returns:
        The rates w (n,).
    """
    A_inv_JT, M = _weighted_gram(J, weights)
    M += damping * damping * np.eye(len(v))
    return _solved_rates(A_inv_JT, M, v)


@compiled
def null_space_motion_kernel(J: np.ndarray, weights: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The homogeneous term of gradient projection (Liegeois 1977), added to eq. 8's rates:
    (I - A^-1 J^T (J A^-1 J^T)^-1 J) z, the part of the joint motion z that leaves the hand still
    (J of it is 0); with A = I, (I - J^+ J) z.  J A^-1 J^T must be regular (not singular).

    Args:
        J: (m, n) task Jacobian.
        weights: (n,) the diagonal of A.
        z: (n,) the joint motion wanted.

    Returns:
        Its projection on the null space of J, (n,).
    """
    A_inv_JT, M = _weighted_gram(J, weights)
    Jz = np.zeros(len(J))
    for r in range(len(J)):
        for i in range(len(z)):
            Jz[r] += J[r, i] * z[i]
    return z - _solved_rates(A_inv_JT, M, Jz)


def optimal_rrl(J: np.ndarray, v: np.ndarray, weights: Optional[Sequence[float]] = None, damping: float = 0.0,
                singular_condition: float = SINGULAR_CONDITION) -> RateSolution:
    """The optimal resolved rate law, eq. 8: w = A^-1 J^T (J A^-1 J^T)^-1 v.

    Of all joint rates w with J w = v (eq. 3) it returns the one of least
    Z = 1/2 w^T A w (eqs. 6-7), for the positive diagonal A = diag(weights).
    weights None (A = I) gives the Moore-Penrose pseudo-inverse solution of
    eq. 9, w = J^T (J J^T)^-1 v.  The m x m system is solved by its Cholesky
    factor, no inverse is formed; eq. 13 applies the same law to a step,
    Delta theta = [RRL] Delta x / s.

    Args:
        J: (m, n) task Jacobian (eq. 2), m <= n.
        v: (m,) task velocity (or task step).
        weights: (n,) the positive diagonal of A; None for A = I (eq. 9).
        damping: lambda >= 0 of damped least squares, (J A^-1 J^T + lambda^2 I);
            an extension of the paper (off by default) that trades the accuracy
            of J w = v for bounded rates near a singularity.
        singular_condition: the condition number of J A^-1 J^T above which the
            step is singular; undamped, the rates are then zero instead of huge.

    Returns:
        RateSolution: the rates w (n,), the condition number of J A^-1 J^T, and whether it is singular.

    Example: three joints, two task rows; A = I spreads the motion over all
    joints, a heavy third joint (A_33 = 100) hardly moves, and J w = v holds both times.

    >>> J = np.array([[1.0, 1.0, 1.0], [0.0, 1.0, 2.0]])
    >>> v = np.array([1.0, 0.0])
    >>> solution = optimal_rrl(J, v)
    >>> print(np.round(solution.rates, 4), np.round(J @ solution.rates, 12), round(solution.condition, 3))
    [ 0.8333  0.3333 -0.1667] [1. 0.] 8.55
    >>> heavy = optimal_rrl(J, v, weights=[1.0, 1.0, 100.0])
    >>> print(np.round(heavy.rates, 4), np.round(J @ heavy.rates, 12) + 0.0, heavy.singular)
    [ 0.9905  0.019  -0.0095] [1. 0.] False
    """
    J, v = as_floats(J, v)
    weights = np.ones(J.shape[1]) if weights is None else as_floats(weights)[0]
    return RateSolution(*optimal_rrl_kernel(J, v, weights, float(damping), float(singular_condition)))


@compiled
def _rrl_step(origins, axes, tip, rows, translation_dim, lower, upper, number, params, gains, posture, posture_weights,
              q, direction, v, damping, singular_condition, velocity_limits, accelerations, period):
    # The servo's entry, called every control period: the arm's layout (in ARM_LAYOUT order), the
    # weighting's kernel pair and the objectives' arrays come unpacked, as numba's dispatcher types
    # positional arrays faster than tuples of them (bench/core_bench.py measures the step); the kernels
    # below take them whole again.
    arm, weighting = (origins, axes, tip, rows, translation_dim, lower, upper), (number, params)
    _, _, J = pose_and_jacobian_kernel(arm, q)
    weights = algorithm_weights(weighting, q, direction, arm[LOWER], arm[UPPER])
    rates, condition, singular = optimal_rrl_kernel(J, v, weights, damping, singular_condition)
    task_rates, null_motion = rates, (weighting[0] == KERNEL_GRADIENT_PROJECTION or gains.max() > 0.0) and not singular
    if null_motion:
        # Faded out toward a singular configuration, where the null space turns fast with q and its
        # motion would flip sign from one period to the next (chatter at full stretch).
        fade = max(0.0, 1.0 - np.log(condition) / np.log(singular_condition))
        # A^-1 z: the objectives' directions in eq. 7's metric, along which every objective improves (the
        # projection is symmetric in it; a heavy joint moves less in the null space too); A = I for gradient projection
        z = (null_space_preference(weighting, q, arm[LOWER], arm[UPPER], False) + objective_motion(
            arm, q, gains, posture, posture_weights)) / weights
        rates = rates + fade * null_space_motion_kernel(J, weights, z)
    held = np.zeros(q.shape[0], dtype=np.bool_)
    if period <= 0.0:
        return rates, weights, condition, singular, 1.0, held, False
    # The rates as the servo's uniform scale to the velocity limits will send them, against the hard limits
    lowest, highest = braking_bounds(q, arm[LOWER], arm[UPPER], accelerations, period)
    scaled, _ = scale_to_limits(rates, velocity_limits)
    if within_bounds(scaled, lowest, highest):
        return rates, weights, condition, singular, 1.0, held, False
    lowest_rate, highest_rate = np.maximum(lowest, -velocity_limits), np.minimum(highest, velocity_limits)
    if null_motion:  # the null-space motion would take a joint past its bound: the share of it the bounds allow
        if within_bounds(task_rates, lowest_rate, highest_rate):
            null = rates - task_rates
            rates = task_rates + largest_share(task_rates, null, lowest_rate, highest_rate) * null
            return rates, weights, condition, singular, 1.0, held, False
        scaled, _ = scale_to_limits(task_rates, velocity_limits)
        if within_bounds(scaled, lowest, highest):  # the task at the velocity limits: the objectives wait
            return task_rates, weights, condition, singular, 1.0, held, False
    rates, _, share, held = bounded_rrl_kernel(J, v, weights, damping, singular_condition, lowest_rate, highest_rate)
    for i in range(q.shape[0]):  # held at a reach limit: the law would take it past, or it sits on its bound
        held[i] = (not lowest[i] <= scaled[i] <= highest[i]) or (held[i] and abs(rates[i]) < velocity_limits[i])
    return rates, weights, condition, singular, share, held, True


class HardLimits(NamedTuple):
    """What rrl_step needs to keep every joint inside its reach limits (krpm_ros.core.hard_limits).

    velocity_limits, accelerations: (n,) float arrays, rad/s and rad/s^2 (inf: none).  period: the
    control period, s, a float.
    """

    velocity_limits: np.ndarray
    accelerations: np.ndarray
    period: float


def rrl_step(arm: Arm, weighting: Weighting, q: np.ndarray, direction: np.ndarray, v: np.ndarray,
             damping: float = 0.0, singular_condition: float = SINGULAR_CONDITION,
             hard_limits: HardLimits | None = None, objectives: NullSpaceObjectives | None = None) -> tuple:
    """One resolved-rate step at joint angles q: J (eq. 2), the weights A of `weighting`, eq. 8 for v,
    and the null-space motion of gradient projection and of the objectives (null_space_motion_kernel, not
    when singular; cut to the share that keeps every joint within its braking bound);
    with hard limits, when the rates scaled to the velocity limits would take a joint past its reach
    limit (hard_limits.braking_bounds), eq. 8 again with that joint held (bounded_rrl_kernel).

    Args:
        arm: the arm.
        weighting: the reach-avoidance algorithm that gives the diagonal of A.
        q: (n,) joint angles, rad.
        direction: (n,) the sign of each joint's last motion (0 when unknown).
        v: (m,) task velocity.
        damping, singular_condition: as in optimal_rrl.
        hard_limits: the limits the rates keep; None: the paper's law alone.
        objectives: the null-space objectives (krpm_ros.core.objectives); None: none.

    Returns:
        (RateSolution, weights): the solution and the diagonal of A (n,) it used.
    """
    floats = np.ascontiguousarray  # (not as_floats: this call is the servo's hot path)
    rates, weights, condition, singular, share, held, bounded = _rrl_step(
        *arm.layout, *weighting.kernel, *(objectives or _NO_OBJECTIVES).kernel, floats(q, dtype=float),
        floats(direction, dtype=float), floats(v, dtype=float), float(damping), float(singular_condition),
        *(hard_limits or _NO_LIMITS))
    return RateSolution(rates, condition, singular, share, held if bounded else None), weights


_NO_LIMITS = (np.ones(1), np.ones(1), 0.0)  # period 0: the kernel checks no bounds
_NO_OBJECTIVES = NullSpaceObjectives()
