"""The optimal resolved rate law (eq. 8): w = A^-1 J^T (J A^-1 J^T)^-1 v, and one step of it at q."""

from typing import NamedTuple, Optional, Sequence

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.kernels import LOWER, UPPER, as_floats, compiled
from krpm_ros.core.kinematics import pose_and_jacobian_kernel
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
    """

    rates: np.ndarray
    condition: float
    singular: bool


@compiled
def extreme_eigenvalues(M: np.ndarray) -> tuple:
    """The smallest and largest eigenvalue of the small symmetric positive semi-definite M.

    Cyclic Jacobi rotations until every off-diagonal entry is below 1e-15 of the
    geometric mean of its diagonal pair, which for such matrices gives the
    eigenvalues, the smallest too, to high relative accuracy (Demmel & Veselic,
    1992); as loops, because at m <= 6 np.linalg.eigvalsh's call overhead
    exceeds the arithmetic (bench/core_bench.py times the step).

    Args:
        M: (m, m) float array, symmetric positive semi-definite (J A^-1 J^T).

    Returns:
        (lowest, highest): its smallest and largest eigenvalue.
    """
    A = M.copy()
    m = len(A)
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
        if not rotated:
            break
    lowest = highest = A[0, 0]
    for i in range(1, m):
        lowest, highest = min(lowest, A[i, i]), max(highest, A[i, i])
    return lowest, highest


@compiled
def _cholesky_solve(M, v):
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
    y = _cholesky_solve(M, v)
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
def _rrl_step(origins, axes, tip, rows, translation_dim, lower, upper, number, params, q, direction, v, damping,
              singular_condition):
    # The servo's entry, called every control period: the arm's layout (in ARM_LAYOUT order) and the
    # weighting's kernel pair come unpacked, as numba's dispatcher types positional arrays faster than
    # tuples of them (bench/core_bench.py measures the step); the kernels below take them whole again.
    arm, weighting = (origins, axes, tip, rows, translation_dim, lower, upper), (number, params)
    _, _, J = pose_and_jacobian_kernel(arm, q)
    weights = algorithm_weights(weighting, q, direction, arm[LOWER], arm[UPPER])
    rates, condition, singular = optimal_rrl_kernel(J, v, weights, damping, singular_condition)
    if weighting[0] == KERNEL_GRADIENT_PROJECTION and not singular:
        # Faded out toward a singular configuration, where the null space turns fast with q and its
        # motion would flip sign from one period to the next (chatter at full stretch).
        fade = max(0.0, 1.0 - np.log(condition) / np.log(singular_condition))
        rates += fade * null_space_motion_kernel(J, weights, null_space_preference(weighting, q, arm[LOWER],
                                                                                          arm[UPPER], False))
    return rates, weights, condition, singular


def rrl_step(arm: Arm, weighting: Weighting, q: np.ndarray, direction: np.ndarray, v: np.ndarray,
             damping: float = 0.0, singular_condition: float = SINGULAR_CONDITION) -> tuple:
    """One resolved-rate step at joint angles q: J (eq. 2), the weights A of `weighting`, eq. 8 for v,
    and for gradient projection its null-space motion (null_space_motion_kernel, not when singular).

    Args:
        arm: the arm.
        weighting: the reach-avoidance algorithm that gives the diagonal of A.
        q: (n,) joint angles, rad.
        direction: (n,) the sign of each joint's last motion (0 when unknown).
        v: (m,) task velocity.
        damping, singular_condition: as in optimal_rrl.

    Returns:
        (RateSolution, weights): the solution of eq. 8 and the diagonal of A (n,) it used.
    """
    floats = np.ascontiguousarray  # (not as_floats: this call is the servo's hot path)
    rates, weights, condition, singular = _rrl_step(
        *arm.layout, *weighting.kernel, floats(q, dtype=float), floats(direction, dtype=float),
        floats(v, dtype=float), float(damping), float(singular_condition))
    return RateSolution(rates, condition, singular), weights
