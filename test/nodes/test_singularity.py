"""Driving the paper's 4-joint arm straight into its stretched-out singular configuration with a twist.

The arm starts bent with the hand on the X axis, (40, -80, 40, 0) deg: hand at X = 3.53 m, and a
twist of +X stretches links 1-3 out (J loses rank at joint 2 = joint 3 = 0, X = 4 m).  Undamped
(damping 0) rrl_node must slow and stop short of it, saying NEAR_SINGULAR; damped (damping > 0)
it must go on with bounded rates, saying so.  Joint rates never exceed their limits.
"""

import time

import numpy as np
import pytest

from conftest import CONFIG, deg
from ros_support import arm_and_rrl_node, positions, set_parameter, stamps, twist

from krpm_interfaces.srv import ResetJoints  # noqa: E402 (ros_support sets the environment)
from std_srvs.srv import Trigger
from geometry_msgs.msg import TwistStamped

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.kinematics import forward_kinematics, task_vector
from krpm_ros.core.rrl import SINGULAR_CONDITION, rrl_step
from krpm_ros.core.hard_limits import scale_to_limits
from krpm_ros.core.servo import Servo, ServoSettings
from krpm_ros.core.status import Code
from krpm_ros.core.weighting import make_weighting

ARM_FILE = str(CONFIG / 'krpm4.yaml')
ARM = load_arm(ARM_FILE)
START = deg(40, -80, 40, 0)
OUTWARD = np.array([0.2, 0.0, 0.0])  # m/s: +X, straight out along the axis the hand is on


def settings(damping=0.0):
    """The servo as rrl_node builds it from its defaults (graded weighting, the arm's velocity limits)."""
    return ServoSettings(velocity_limits=ARM.velocity_limits, damping=damping, weighting=make_weighting('graded'))


def simulate(start=START, v=OUTWARD, seconds=5.0, dt=0.01):
    """The servo with a perfect arm (the mock arm's integration) at 100 Hz: joint angles and rates per period."""
    servo = Servo(ARM, settings())
    q, qs, rates = start.copy(), [], []
    for _ in range(int(seconds / dt)):
        w = servo.twist(q, v).rates
        q = np.clip(q + w * dt, ARM.lower, ARM.upper)
        qs.append(q)
        rates.append(w)
    return np.array(qs), np.array(rates)


def test_near_the_singularity_the_servo_slows_what_would_jump_past_it():
    """Why the node slows down: eq. 8 scaled to the velocity limits crosses the singular configuration in a
    single control period; the servo's rates (the node's code path) slow and keep joint 2 on its side."""
    q = deg(0.25, -0.5, 0.25, 0)  # half a degree bent at joint 2, the hand 20 um short of X = 4 m
    servo = Servo(ARM, settings())
    out = servo.twist(q, OUTWARD)
    unslowed = scale_to_limits(rrl_step(ARM, make_weighting('graded'), q, np.zeros(ARM.n), OUTWARD)[0].rates,
                               ARM.velocity_limits)[0]
    assert (q + 0.01 * unslowed)[1] > 0  # a period of it: past joint 2 = 0, to the mirror image
    assert out.code == Code.NEAR_SINGULAR and out.scale < 1.0, out.message
    assert (q + 0.01 * out.rates)[1] < 0


def test_the_guard_slows_to_a_stop_short_of_the_singularity():
    q, rates = simulate()
    x = np.array([task_vector(ARM, forward_kinematics(ARM, qk))[0] for qk in q])
    assert np.all(q[:, 1] < 0) and np.all(x < 4.0)  # never at or past the stretched-out configuration
    assert x[-1] > 3.9999  # ...but right up to it
    assert np.abs(rates[-50:]).max() < 1e-3  # stopped
    assert np.all(np.abs(rates) <= ARM.velocity_limits * (1 + 1e-9))


def test_the_approach_has_a_time_constant_of_0_2_s_and_ends_at_a_quarter_of_singular_condition():
    # The README's NEAR_SINGULAR row: g = condition^-1/2 (of J A^-1 J^T, A the weights) closes on its stop value,
    # that of 1/4 of singular_condition, by dt / 0.2 s of the gap each period dt
    servo, q, conditions, slowed = Servo(ARM, settings()), START.copy(), [], []
    for _ in range(500):  # 5 s at 100 Hz
        out = servo.twist(q, OUTWARD)
        q = np.clip(q + out.rates * 0.01, ARM.lower, ARM.upper)
        conditions.append(out.condition)
        slowed.append(out.code == Code.NEAR_SINGULAR)
    conditions, slowed = np.array(conditions), np.array(slowed)
    stop = 0.25 * SINGULAR_CONDITION
    assert conditions[-1] == pytest.approx(stop, rel=1e-3) and conditions.max() <= stop
    gap = conditions ** -0.5 - stop ** -0.5
    shrink = gap[1:][slowed[1:]] / gap[:-1][slowed[1:]]
    assert slowed.sum() > 100 and np.median(shrink) == pytest.approx(1.0 - 0.01 / 0.2, abs=1e-3)


@pytest.fixture(scope='module')
def ros(tmp_path_factory):
    with arm_and_rrl_node(tmp_path_factory.mktemp('singularity_logs'), ARM_FILE,
                          mock_params={'initial_positions': START.tolist()}) as client:
        client.twist_pub = client.node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10)
        yield client


def drive(ros, damping, seconds):
    """From START, stream the outward twist for `seconds`: (joint angles, hand X, commands, statuses)."""
    assert set_parameter(ros, 'damping', damping).successful
    ros.call(Trigger, '/rrl_node/stop', Trigger.Request())
    assert ros.call(ResetJoints, '/mock_arm_node/reset', ResetJoints.Request(positions=START.tolist())).success
    time.sleep(0.2)
    for recorder in (ros.joint_states, ros.commands, ros.status):
        recorder.clear()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ros.twist_pub.publish(twist(x=OUTWARD[0]))
        time.sleep(0.02)
    q = positions(ros.joint_states.snapshot(), ARM.joint_names)
    x = np.array([task_vector(ARM, forward_kinematics(ARM, qk))[0] for qk in q])
    commands, times = ros.commands.timed()
    rates, times = np.array([m.data for m in commands]), np.array(times)
    assert np.all(np.isfinite(rates)) and np.all(np.abs(rates) <= ARM.velocity_limits * (1 + 1e-9))
    return q, x, rates, times, ros.status.snapshot()


def test_undamped_node_slows_and_stops_short_of_the_singularity(ros):
    q, x, rates, times, statuses = drive(ros, 0.0, 5.0)
    near = [s for s in statuses if s.code == Code.NEAR_SINGULAR]
    print(f'\nundamped: hand X from {x[0]:.4f} to {x[-1]:.6f} m, max joint rate {np.abs(rates).max():.3f} rad/s, '
          f'{len(near)} NEAR_SINGULAR statuses, last: {near[-1].message if near else None}')
    assert near and 'slowed' in near[-1].message and near[-1].scale < 1.0
    assert np.all(q[:, 1] < 0) and np.all(q[:, 2] > 0)  # never through to the mirror image
    assert x.max() < 4.0 and x[-1] > 3.999  # stopped right before the stretched-out configuration
    assert np.abs(rates[times > times[-1] - 0.5]).max() < 0.01  # at rest at the end, no chatter
    # Moving away is not slowed: a twist of -X brings it back at the speed the servo gives from the stopped
    # joints (the core Servo with a perfect arm, as the node and the mock run it), over the same window.
    sim = simulate(q[-1], -OUTWARD, seconds=1.0)[0]
    sim_x = np.array([task_vector(ARM, forward_kinematics(ARM, qk))[0] for qk in sim])
    expected = -np.polyfit(np.arange(len(sim))[30:] * 0.01, sim_x[30:], 1)[0]
    assert expected == pytest.approx(0.2, rel=0.02)  # the commanded speed: off the singularity, under the limits
    ros.joint_states.clear()
    start = time.monotonic()
    while time.monotonic() < start + 1.0:
        ros.twist_pub.publish(twist(x=-0.2))
        time.sleep(0.02)
    states, received = ros.joint_states.timed()
    back = np.array([task_vector(ARM, forward_kinematics(ARM, qk))[0] for qk in positions(states, ARM.joint_names)])
    t = stamps(states)
    steady = np.array(received) > start + 0.3  # past the first twist's trip through both nodes
    speed = -np.polyfit(t[steady], back[steady], 1)[0]
    print(f'back at {speed:.4f} m/s, the servo commands {expected:.4f} m/s')
    # 5%: the hand speed of the rates changes to second order as the arm bends back, and the mock's
    # integration over periods of uneven length under load
    assert speed == pytest.approx(expected, rel=0.05)


def test_damped_node_passes_with_bounded_rates_and_says_so(ros):
    try:
        q, x, rates, times, statuses = drive(ros, 0.05, 5.0)
    finally:
        assert set_parameter(ros, 'damping', 0.0).successful
    said = [s for s in statuses if s.code in (Code.NEAR_SINGULAR, Code.SINGULAR)]
    print(f'\ndamped 0.05: hand X from {x[0]:.4f} to {x[-1]:.6f} m, max joint rate {np.abs(rates).max():.3f} '
          f'rad/s, last: {said[-1].message if said else None}')
    assert said and 'damped least squares' in said[-1].message
    assert x[-1] > 3.999 and x.max() <= 4.0 + 1e-9  # all the way to the stretched-out arm
    assert np.abs(rates[times > times[-1] - 0.5]).max() < 0.05  # damped to rest there, no chatter
