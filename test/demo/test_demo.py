"""The demo (a short run on the real nodes), its figures and its table."""

import subprocess

import numpy as np
import pytest
from PIL import Image

from ros_support import executable  # sets the ROS environment

from krpm_ros.demo.maneuvers import BY_NAME, FIG4_JERK, JERK_WINDOW, MANEUVERS, Trace, commanded_jerk


def trace(j3, reached=True, error=1e-9):
    joints = np.zeros((len(j3), 4))
    joints[:, 2] = j3
    return Trace(joints, np.zeros((len(j3), 3)), error, error, 0.0, reached)


def test_the_verdict_comes_from_the_data():
    m = BY_NAME['figure4_tolerance']  # keeps >= -100 and ends inside the 10 deg zone
    assert m.holds(trace([-90, -95, -92]), {})
    assert not m.holds(trace([-90, -101, -92]), {})  # passed the limit
    assert not m.holds(trace([-90, -95, -80]), {})  # left the zone
    assert not m.holds(trace([-90, -95, -92], error=1e-3), {})  # missed the target
    m = BY_NAME['figure4_graded']
    assert m.holds(trace([-90, -95, -80]), {}) and not m.holds(trace([-90, -95, -92]), {})


def test_the_commanded_jerk_is_the_slope_of_the_acceleration_and_a_step_reads_as_its_height_over_the_window():
    t = np.arange(0.0, 1.0, 0.01) + np.random.default_rng(0).uniform(-0.002, 0.002, 100)  # ticks off their period
    ramp = np.column_stack([30.0 * t ** 2 / 2, np.zeros_like(t)])  # jerk 30 rad/s^3 on joint 1
    times, jerk = commanded_jerk(t, ramp)
    assert len(times) > 20 and np.allclose(jerk[:, 0], 30.0, rtol=1e-2) and np.all(jerk[:, 1] == 0.0)
    step = np.column_stack([np.maximum(t - 0.5, 0.0) * 10.0, np.zeros_like(t)])  # 10 rad/s^2 from 0.5 s
    assert np.abs(commanded_jerk(t, step)[1]).max() == pytest.approx(10.0 / JERK_WINDOW, rel=0.1)
    assert len(commanded_jerk(t[:5], ramp[:5])[0]) == 0  # shorter than two windows: nothing to say
    assert commanded_jerk(np.zeros(0), np.zeros((0, 2)))[1].shape == (0, 2)  # planned only: no commands


def test_the_jerk_claims_come_from_the_commands():
    t = np.arange(0.0, 2.0, 0.01)
    smooth = trace([-90, -95, -80])
    smooth.command_times, smooth.commands = t, np.column_stack([FIG4_JERK * t ** 2 / 2] + [np.zeros_like(t)] * 3)
    stepped = trace([-90, -95, -80])
    stepped.command_times, stepped.commands = t, np.column_stack([np.maximum(t - 1, 0) * 15.0] + [0 * t] * 3)
    limited, plain = BY_NAME['figure4_sim_jerk'], BY_NAME['figure4_sim_acceleration']
    assert limited.holds(smooth, {}) and not limited.holds(stepped, {})
    assert plain.holds(stepped, {}) and not plain.holds(smooth, {})
    assert not limited.holds(trace([-90, -95, -80]), {})  # no commands recorded: nothing bears it out


def test_the_collision_claims_come_from_the_path_done_and_the_clearance():
    steered, halted = BY_NAME['collision_redundancy'], BY_NAME['collision_slow_down']

    def twist_run(completed, clearance, off_line=0.0):
        run = trace([-90, -95, -80])
        run.completed, run.clearance, run.path_deviation = completed, clearance, off_line
        return run
    assert steered.holds(twist_run(0.96, 0.05), {}) and not halted.holds(twist_run(0.96, 0.05), {})
    assert halted.holds(twist_run(0.62, 0.0104), {}) and not steered.holds(twist_run(0.62, 0.0104), {})
    assert not steered.holds(twist_run(0.96, 0.005), {}) and not halted.holds(twist_run(0.62, 0.005), {})  # touched
    assert not steered.holds(twist_run(0.96, 0.05, off_line=0.01), {})  # the hand left its line


def test_every_maneuver_has_a_claim_and_a_judge():
    assert len({m.name for m in MANEUVERS}) == len(MANEUVERS)
    for m in MANEUVERS:
        assert m.claim and callable(m.holds)


RUN = ('figure4', 'collision')  # the maneuvers the run takes (demo --only figure4,collision)


@pytest.fixture(scope='module')
def demo_run(tmp_path_factory):
    """The demo's Figure 4 maneuvers and its twist past a ball, recorded and plotted."""
    out = tmp_path_factory.mktemp('demo')
    run = subprocess.run([str(executable('demo')), '--quick', '--only', ','.join(RUN), '-o', str(out)],
                         capture_output=True, text=True, timeout=300)
    return out, run


def test_demo_runs_and_says_where_the_outputs_are(demo_run):
    out, run = demo_run
    assert run.returncode == 0, run.stdout + run.stderr
    assert '[demo] Figure 4  figure4_graded' in run.stdout  # progress: which maneuver, which algorithm
    assert str(out / 'figure4.png') in run.stdout and str(out / 'table.md') in run.stdout
    assert (out / 'bag' / 'metadata.yaml').is_file()


# figsize (inches) x the 110 dpi of krpm_ros/demo/figures.py: the pixel size each figure must have
FIGURE_SIZES = {'figure4.png': (825, 495), 'joints.png': (880, 440), 'hand_path.png': (715, 605),
                'weights.png': (880, 440), 'figure4_jerk.png': (825, 770), 'collision.png': (924, 506),
                'markers.png': (1386, 836)}  # the markers of six moments: 3 x 2 panels of 4.2 x 3.8 in


@pytest.mark.parametrize('name', sorted(FIGURE_SIZES))
def test_figures_decode_to_drawn_images_of_their_size(demo_run, name):
    with Image.open(demo_run[0] / name) as image:
        assert image.format == 'PNG' and image.size == FIGURE_SIZES[name]
        pixels = np.asarray(image.convert('RGB')).reshape(-1, 3)
    drawn = np.any(pixels < 250, axis=1)  # not the white background
    assert 0.02 < drawn.mean() < 0.6, drawn.mean()  # axes, labels and traces, not a blank or filled canvas
    coloured = np.ptp(pixels.astype(int), axis=1) > 60  # traces are coloured; text, axes and grid are grey
    assert coloured.mean() > 0.002, coloured.mean()  # at least a trace's worth of line


def test_table_judges_each_maneuver(demo_run):
    lines = (demo_run[0] / 'table.md').read_text().splitlines()
    header = [cell.strip() for cell in lines[0].strip('|').split('|')]
    rows = [dict(zip(header, (cell.strip() for cell in line.strip('|').split('|')))) for line in lines[2:]]
    ran = [m for m in MANEUVERS if any(part in m.name for part in RUN)]  # the run's --only
    assert [row['maneuver'] for row in rows] == [m.name for m in ran]
    for row, m in zip(rows, ran):
        assert row['the paper says'] == m.claim and row['algorithm'] == m.algorithm
        assert row['holds'] == 'yes', row


def test_plot_bag_replots_a_recorded_run(demo_run, tmp_path):
    run = subprocess.run([str(executable('plot_bag')), str(demo_run[0] / 'bag'), '-o', str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / 'figure4.png').is_file() and (tmp_path / 'table.md').is_file()
    assert (tmp_path / 'table.md').read_text() == (demo_run[0] / 'table.md').read_text()
