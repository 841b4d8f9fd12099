"""The optimal resolved rate law, eq. 8."""

import numpy as np
import pytest

from conftest import deg
from krpm_ros.core.kinematics import jacobian
from krpm_ros.core.rrl import SINGULAR_CONDITION, extreme_eigenvalues, optimal_rrl


def null_space(J):
    return np.linalg.svd(J)[2][J.shape[0]:].T


@pytest.fixture(params=['krpm4', 'panda'])
def arm(request):
    return request.getfixturevalue(request.param)


def test_rates_satisfy_the_rate_equation(arm):
    rng = np.random.default_rng(0)
    solved = 0
    for _ in range(100):
        J = jacobian(arm, rng.uniform(arm.lower, arm.upper))
        v = rng.normal(size=arm.m)
        A = rng.uniform(1, 100, arm.n)
        solution = optimal_rrl(J, v, A)
        if not solution.singular:
            solved += 1
            np.testing.assert_allclose(J @ solution.rates, v, atol=1e-9)
    assert solved >= 95


def test_identity_weights_give_the_moore_penrose_solution(arm):
    rng = np.random.default_rng(1)
    for _ in range(50):
        J = jacobian(arm, rng.uniform(arm.lower, arm.upper))
        v = rng.normal(size=arm.m)
        np.testing.assert_allclose(optimal_rrl(J, v).rates, np.linalg.pinv(J) @ v, atol=1e-9)
        np.testing.assert_allclose(optimal_rrl(J, v, np.ones(arm.n)).rates, np.linalg.pinv(J) @ v, atol=1e-9)


def test_weighted_solution_has_the_least_weighted_norm(arm):
    rng = np.random.default_rng(2)
    checked = 0
    for _ in range(50):
        J = jacobian(arm, rng.uniform(arm.lower, arm.upper))
        v = rng.normal(size=arm.m)
        A = rng.uniform(1, 100, arm.n)
        solution = optimal_rrl(J, v, A)
        if solution.singular:  # random configurations can land next to a singularity
            continue
        checked += 1
        w = solution.rates
        best = w @ (A * w)
        N = null_space(J)
        for _ in range(20):
            other = w + N @ rng.normal(scale=0.1, size=N.shape[1])
            np.testing.assert_allclose(J @ other, v, atol=1e-9)  # still a solution
            assert other @ (A * other) > best
    assert checked >= 45


def test_heavier_weight_moves_that_joint_less(krpm4):
    J = jacobian(krpm4, deg(90, -90, 0, 0))
    v = np.array([0.0, 1.0, 0.0])
    rates = [abs(optimal_rrl(J, v, [1, a, 1, 1]).rates[1]) for a in (1, 2, 10, 100)]
    assert rates == sorted(rates, reverse=True) and rates[-1] < rates[0] / 10


def test_singular_configuration_is_reported_not_huge_rates(krpm4):
    J = jacobian(krpm4, np.zeros(4))  # stretched out: no motion along X possible
    solution = optimal_rrl(J, np.array([1.0, 0.0, 0.0]))
    assert solution.singular and solution.condition > SINGULAR_CONDITION
    assert np.all(solution.rates == 0.0)


def test_near_singular_rates_grow_until_the_threshold(krpm4):
    # Stretched out, J's smallest singular value sigma shrinks with eps.  The least-norm rates
    # w = V S^-1 U^T v have |w| >= |u^T v| / sigma (u: sigma's left singular vector), so they
    # grow as sigma falls, until the condition of J J^T passes SINGULAR_CONDITION: then zero.
    v = np.array([0.01, 0.0, 0.0])
    norms = []
    for eps, singular in ((1e-1, False), (3e-2, False), (1e-2, False), (3e-3, False), (3e-4, True), (0.0, True)):
        J = jacobian(krpm4, [0, eps, 0, 0])
        solution = optimal_rrl(J, v)
        assert solution.singular is singular
        assert np.all(np.isfinite(solution.rates))
        if singular:
            assert np.all(solution.rates == 0.0)
            continue
        U, sigma, _ = np.linalg.svd(J)
        norms.append(np.linalg.norm(solution.rates))
        assert norms[-1] >= abs(U[:, -1] @ v) / sigma[-1] * (1 - 1e-9)
    assert all(later > earlier for earlier, later in zip(norms, norms[1:])), norms


def test_damping_bounds_the_rates_through_a_singularity(krpm4):
    # Damped least squares with A = I, J = U S V^T: w = V diag(s / (s^2 + lambda^2)) U^T v, and
    # s / (s^2 + lambda^2) <= 1 / (2 lambda) (largest at s = lambda), so |w| <= |v| / (2 lambda);
    # the hand then moves J w = U diag(s^2 / (s^2 + lambda^2)) U^T v: close to v where s >> lambda.
    damping = 0.05
    for v in (np.array([0.1, 0.0, 0.0]), np.array([0.0, 0.1, 0.02])):
        for eps in (1e-2, 1e-4, 0.0):
            J = jacobian(krpm4, [0, eps, 0, 0])
            solution = optimal_rrl(J, v, damping=damping)
            assert np.all(np.isfinite(solution.rates))
            assert np.linalg.norm(solution.rates) <= np.linalg.norm(v) / (2 * damping) * (1 + 1e-12)
            U, s, _ = np.linalg.svd(J, full_matrices=False)
            moved = U @ (s ** 2 / (s ** 2 + damping ** 2) * (U.T @ v))
            np.testing.assert_allclose(J @ solution.rates, moved, atol=1e-12)
    # away from singularities small damping barely changes the answer
    v = np.array([0.1, 0.0, 0.0])
    J = jacobian(krpm4, deg(90, 0, -90, 0))
    np.testing.assert_allclose(optimal_rrl(J, v, damping=1e-4).rates, optimal_rrl(J, v).rates, atol=1e-7)


def test_extreme_eigenvalues_match_lapack_on_ill_conditioned_matrices():
    # The condition number decides "singular"; the compiled Jacobi must agree with LAPACK.
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(3000):
        m = int(rng.integers(1, 7))
        n = m + int(rng.integers(0, 5))
        J = rng.normal(size=(m, n)) * 10.0 ** rng.uniform(-3, 3, size=(m, 1))
        if rng.random() < 0.3:  # two nearly parallel rows
            J[-1] = J[0] * (1.0 + 10.0 ** rng.uniform(-12, -3))
        weights = 10.0 ** rng.uniform(0, 2, n)
        M = J @ (J.T / weights[:, None])
        M = (M + M.T) / 2.0
        lowest, highest = extreme_eigenvalues(M)
        reference = np.linalg.eigvalsh(M)
        assert highest == pytest.approx(reference[-1], rel=1e-12)
        if reference[0] > 0.0 and reference[-1] / reference[0] < 1e10:
            worst = max(worst, abs(highest / lowest / (reference[-1] / reference[0]) - 1.0))
    assert worst < 1e-5
