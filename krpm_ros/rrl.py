"""The optimal resolved rate law (eq. 8): w = A^-1 J^T (J A^-1 J^T)^-1 v."""

from typing import NamedTuple

import numpy as np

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


def optimal_rrl(J, v, weights=None, damping=0.0, singular_condition=SINGULAR_CONDITION):
    """The optimal resolved rate law, eq. 8: w = A^-1 J^T (J A^-1 J^T)^-1 v.

    Of all joint rates w with J w = v (eq. 3) it returns the one of least
    Z = 1/2 w^T A w (eqs. 6-7), for the positive diagonal A = diag(weights).
    weights None (A = I) gives the Moore-Penrose pseudo-inverse solution of
    eq. 9.  The m x m system is solved, no inverse is formed; eq. 13 applies
    the same law to a step, Delta theta = [RRL] Delta x / s.

    damping: lambda >= 0 of damped least squares, (J A^-1 J^T + lambda^2 I);
        an extension of the paper (off by default) that trades the accuracy
        of J w = v for bounded rates near a singularity.
    singular_condition: the condition number of J A^-1 J^T above which the
        step is singular; undamped, the rates are then zero instead of huge.
    """
    J = np.asarray(J, dtype=float)
    A_inv_JT = J.T if weights is None else J.T / np.asarray(weights, dtype=float)[:, None]
    M = J @ A_inv_JT
    eig = np.linalg.eigvalsh(M)  # M is symmetric positive semi-definite
    condition = eig[-1] / eig[0] if eig[0] > 0.0 else np.inf
    singular = not condition <= singular_condition
    if damping > 0.0:
        M = M + damping * damping * np.eye(len(M))
    elif singular:
        return RateSolution(np.zeros(J.shape[1]), condition, True)
    return RateSolution(A_inv_JT @ np.linalg.solve(M, v), condition, singular)
