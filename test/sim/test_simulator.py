"""The MuJoCo arm without processes: its model from the arm files and URDF, its drives, its hard stops."""

import mujoco
import numpy as np
import pytest

from conftest import CONFIG
from krpm_ros.core.arm_file import arm_from_urdf
from krpm_ros.sim.model import DEFAULT_EFFORT_LIMIT, default_inertias, urdf_dynamics
from krpm_ros.sim.simulator import SimSettings, SimulatedArm

SETTINGS = SimSettings(physics_rate=1000.0, velocity_gain=100.0, position_gain=50.0, damping=0.1,
                       command_timeout=0.1)
GAZ_MASSES = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]  # kg, Gaz et al. 2019


@pytest.fixture(scope='module')
def panda_urdf():
    xml = (CONFIG / 'panda.urdf').read_text()
    return xml, arm_from_urdf(xml, 'panda_link0', 'panda_link8')


def krpm_sim(arm, q=None):
    return SimulatedArm(arm, default_inertias(arm), np.full(arm.n, DEFAULT_EFFORT_LIMIT), SETTINGS,
                        arm.default_positions if q is None else q, 0.0)


def run(sim, start, end, each=None):
    """Advance in 2 ms steps (as sim_arm_node at 500 Hz), calling each(t) before every step."""
    for t in np.arange(start, end, 0.002):
        if each:
            each(t)
        sim.advance(t + 0.002)


def test_planar_links_are_unit_rods_of_one_kilogram(krpm4):
    links = default_inertias(krpm4)
    assert [link.mass for link in links] == [1.0] * 4
    assert np.allclose(links[0].com, [0.5, 0.0, 0.0])
    assert links[0].inertia[1, 1] == pytest.approx((3 * 0.05 ** 2 + 1.0) / 12)  # m (3 r^2 + L^2) / 12


def test_the_panda_urdf_gives_its_published_inertials_and_efforts(panda_urdf):
    dynamics = urdf_dynamics(*panda_urdf)
    assert [link.mass for link in dynamics.inertias] == GAZ_MASSES
    assert dynamics.effort_limits.tolist() == [87.0] * 4 + [12.0] * 3


@pytest.mark.parametrize('which', ['krpm4', 'panda'])
def test_gravity_is_compensated_the_arm_holds_still(which, krpm4, panda_urdf):
    if which == 'krpm4':
        sim, arm = krpm_sim(krpm4), krpm4
    else:
        xml, arm = panda_urdf
        sim = SimulatedArm(arm, *urdf_dynamics(xml, arm), SETTINGS, arm.default_positions, 0.0)
    run(sim, 0.0, 1.0)
    q, qd, effort = sim.state()
    assert np.abs(q - arm.default_positions).max() < 1e-9 and np.abs(qd).max() < 1e-9
    if which == 'panda':
        assert abs(effort[1]) > 1.0  # the drive holds the shoulder against gravity


def test_velocity_servo_follows_the_rates_and_brakes_when_they_stop(krpm4):
    sim, w = krpm_sim(krpm4), np.array([0.3, -0.2, 0.1, 0.5])
    run(sim, 0.0, 0.5, lambda t: sim.command_velocity(w, t))
    assert np.allclose(sim.state()[1], w, rtol=0.01, atol=1e-3)
    run(sim, 0.5, 0.8)  # no command for longer than command_timeout: zero velocity
    assert np.abs(sim.state()[1]).max() < 1e-3


POSITION_OVERSHOOT = 0.1  # rad: README, "overshoots a 0.2 rad step by less than 0.1 rad"


def test_position_servo_settles_exactly_overshooting_little(krpm4):
    """Each joint's servo is critically damped on its own inertia; the links' coupling makes one overshoot."""
    sim = krpm_sim(krpm4)
    start, target = krpm4.default_positions, krpm4.default_positions + 0.2
    sim.command_position(target)
    past = []  # rad past the target, in the direction of the step, at every step of the run
    # the joints' coupled inertia leaves a slower mode than each servo's own (14 1/s here)
    run(sim, 0.0, 2.0, lambda t: past.append((sim.state()[0] - target) * np.sign(target - start)))
    assert np.abs(sim.state()[0] - target).max() < 1e-9
    assert 0.0 < np.max(past) < POSITION_OVERSHOOT


def test_trajectory_is_followed_with_its_rates(krpm4):
    from krpm_ros.core.trajectory import TimedPath
    sim, q0 = krpm_sim(krpm4), krpm4.default_positions
    sim.command_trajectory(TimedPath(np.array([q0, q0 + 0.5]), np.array([0.0, 1.0])), 0.0)
    run(sim, 0.0, 0.5)
    q, qd, _ = sim.state()
    assert np.abs(q - (q0 + 0.25)).max() < 1e-3 and np.allclose(qd, 0.5, atol=1e-2)
    run(sim, 0.5, 2.5)
    assert np.abs(sim.state()[0] - (q0 + 0.5)).max() < 1e-9


def test_reach_limits_are_hard_stops(krpm4):
    """README: "a joint driven into one stops within 10 mrad of it" (at 1.5 rad/s), over the whole run."""
    sim = krpm_sim(krpm4, np.array([2.7, 0.0, 0.0, 0.0]))
    q = []
    run(sim, 0.0, 1.0, lambda t: (sim.command_velocity(np.array([1.5, 0.0, 0.0, 0.0]), t), q.append(sim.state()[0][0])))
    assert max(q) - krpm4.upper[0] < 0.01
    assert sim.state()[0][0] == pytest.approx(krpm4.upper[0], abs=0.005)


def test_an_arm_files_drives_saturate_at_1000_n_m_on_rotors_of_0_01_kg_m2(krpm4):
    # README: links without URDF dynamics get an effort limit of 1000 N m and every joint a rotor inertia of
    # 0.01 kg m^2.  A 20 rad/s step asks the velocity servos (gain 100/s times the joint's inertia) of the
    # first three joints for far more: each gives 1000 N m, no more.  The last joint turns only the last rod
    # (1 kg, 1 m, radius 0.05 m, about its end): MuJoCo's inertia matrix has that rod's
    # m (3 r^2 + L^2) / 12 + m (L / 2)^2 plus the rotor's on its diagonal
    sim = krpm_sim(krpm4, np.zeros(krpm4.n))
    efforts = []
    def step(t):
        sim.command_velocity(np.full(krpm4.n, 20.0), t)
        efforts.append(sim.state()[2])
    run(sim, 0.0, 0.01, step)
    np.testing.assert_allclose(np.abs(efforts).max(axis=0)[:3], 1000.0, rtol=1e-9)
    assert np.abs(efforts).max() <= 1000.0 * (1 + 1e-9)
    inertia = np.zeros((krpm4.n, krpm4.n))
    mujoco.mj_fullM(sim.model, sim.data, inertia)
    assert inertia[-1, -1] == pytest.approx((3 * 0.05 ** 2 + 1.0) / 12 + 0.25 + 0.01, rel=1e-12)
