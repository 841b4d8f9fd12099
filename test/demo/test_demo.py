"""The demo (a short run on the real nodes), its figures and its table."""

import subprocess

import numpy as np
import pytest
from PIL import Image

from ros_support import executable  # sets the ROS environment

from krpm_ros.demo.maneuvers import BY_NAME, MANEUVERS, Trace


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


def test_every_maneuver_has_a_claim_and_a_judge():
    assert len({m.name for m in MANEUVERS}) == len(MANEUVERS)
    for m in MANEUVERS:
        assert m.claim and callable(m.holds)


@pytest.fixture(scope='module')
def demo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('demo')
    run = subprocess.run([str(executable('demo')), '--quick', '--only', 'figure4', '-o', str(out)],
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
                'weights.png': (880, 440)}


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
    ran = [m for m in MANEUVERS if 'figure4' in m.name]  # the run's --only figure4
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
