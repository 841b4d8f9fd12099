"""Task axes (Arm.controlling, rrl_node's task_axes): the RRL solves the chosen rows of J, the hand does what
those axes ask, and the axes left free add redundancy the weights use."""

import numpy as np
import pytest

from krpm_ros.core.controller import Controller
from krpm_ros.core.goal_move import goal_move
from krpm_ros.core.kinematics import forward_kinematics, jacobian
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.rrl import rrl_step
from krpm_ros.core.status import Code
from krpm_ros.core.weighting import make_weighting


@pytest.mark.parametrize('text, axes', [
    ('position', ('x', 'y', 'z')),
    ('rz, x', ('x', 'rz')),  # the kind's order, whatever the text's
    ('orientation z', ('z', 'rx', 'ry', 'rz')),
    ('', ()), ('all', ()),
])
def test_task_axes_are_named_as_people_write_them(panda, text, axes):
    arm = panda.controlling(text)
    assert arm.task_axes == axes and arm.m == (len(axes) or 6)
    np.testing.assert_array_equal(jacobian(arm, panda.default_positions),
                                  jacobian(panda, panda.default_positions)[arm.task_index])


def test_a_planar_arm_has_its_own_axes_and_an_unknown_one_is_refused(krpm4, panda):
    assert krpm4.controlling('position').task_axes == ('x', 'z') and krpm4.controlling('pitch').translation_dim == 0
    with pytest.raises(ValueError, match="task_axes: unknown axis 'y' \\(a planar arm's: x, z, pitch"):
        krpm4.controlling('x y')
    with pytest.raises(ValueError, match="unknown axis 'pitch'"):
        panda.controlling('pitch')


def test_position_only_does_the_hand_velocity_with_less_joint_motion(panda):
    # Of all rates that move the hand at v, the full pose's (v and no rotation) is one: the optimum of eq. 7
    # over the larger set is never dearer, and cheaper where the freed rotation helps
    rng = np.random.default_rng(3)
    position = panda.controlling('position')
    weighting = make_weighting('graded')
    cheaper = []
    for _ in range(50):
        q = panda.lower + (panda.upper - panda.lower) * rng.uniform(0.1, 0.9, panda.n)
        direction, v = rng.choice([-1.0, 1.0], panda.n), rng.normal(0.0, 0.1, 3)
        free, weights = rrl_step(position, weighting, q, direction, v)
        full, _ = rrl_step(panda, weighting, q, direction, np.r_[v, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(jacobian(panda, q)[:3] @ free.rates, v, atol=1e-10)
        cost_free, cost_full = free.rates @ (weights * free.rates), full.rates @ (weights * full.rates)
        assert cost_free <= cost_full * (1 + 1e-9)
        cheaper.append(cost_free / cost_full)
    print(f'position only: Z = 1/2 w^T A w at {np.median(cheaper):.0%} (median) of the full pose\'s')
    assert np.median(cheaper) < 0.8


def test_a_position_only_goal_move_reaches_the_position_in_any_orientation(panda):
    rng = np.random.default_rng(4)
    position = panda.controlling('position')
    for _ in range(10):
        target = forward_kinematics(panda, rng.uniform(panda.lower, panda.upper))
        turned = type(target)(target.position, np.eye(3))  # an orientation it may not reach: not asked for
        result = goal_move(position, panda.default_positions, turned, 80, make_weighting('graded'),
                           hard_limits=True, fallback='joint_space')
        assert result.reached, result.message
        reached = forward_kinematics(panda, result.final_positions).position
        assert np.linalg.norm(reached - target.position) <= 1e-6 and result.orientation_error == 0.0
        assert result.task_axes == ('x', 'y', 'z')


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def test_the_controller_servos_and_plans_the_parameters_axes_a_request_its_own(panda):
    clock = Clock()
    controller = Controller(panda, {**defaults(RRL_NODE, panda), 'task_axes': 'position'}, clock, clock)
    q = panda.default_positions + 0.2
    controller.joint_state(q, None, 0.0)
    # A twist's angular part is ignored: the rates move the hand at the linear part, whatever they turn it
    assert controller.twist(np.array([0.05, 0.0, 0.0, 0.0, 0.0, 1.0]), None) is None
    for _ in range(20):  # past the first periods' ramp within the acceleration limits
        clock.t += 0.01
        controller.joint_state(q, None, 0.0)
        rates = controller.next_command(clock()).rates
    np.testing.assert_allclose(jacobian(panda, q)[:3] @ rates, [0.05, 0.0, 0.0], atol=1e-9)
    target = forward_kinematics(panda, panda.default_positions)
    result, code, _ = controller.plan(target, None, 80)
    assert code == Code.OK and result.task_axes == ('x', 'y', 'z')
    full, code, _ = controller.plan(target, None, 80, task_axes='all')
    assert code == Code.OK and full.task_axes == () and full.orientation_error <= 1e-9
    assert controller.plan(target, None, 80, task_axes='x w') == (
        None, Code.INVALID_REQUEST, "task_axes: unknown axis 'w' (a spatial arm's: x, y, z, rx, ry, rz, or "
                                    "position, orientation, all)")
    with pytest.raises(ValueError, match="unknown axis 'yaw'"):
        controller.settings_for({**controller.parameters, 'task_axes': 'yaw'})
