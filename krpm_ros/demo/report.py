"""Figures and a table from a bag recorded from krpm_ros nodes (the library behind plot_bag).

Any bag with joint_states gives joint traces, the hand path, (with
rrl_node's ~/status) the weights A over time and (with its ~/markers) what
RViz or Foxglove showed, drawn offscreen.  A bag of the demo (maneuvers
labelled on /krpm_demo/maneuver) also gives the paper's Figures 2 to 6, the
step-size study and table.md, judged from the recorded data.
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from krpm_ros.demo import figures
from krpm_ros.core.arm import PLANAR, SPATIAL
from krpm_ros.core.arm_file import DEFAULT_ARM, find_arm_file, load_arm, package_config
from krpm_ros.bag.reader import Bag
from krpm_ros.core.kinematics import forward_kinematics, task_vector
from krpm_ros.demo.maneuvers import BY_NAME, Trace

LABEL_TOPIC = '/krpm_demo/maneuver'
REQUEST_RECEIVED, RESPONSE_SENT = 1, 2  # service_msgs/msg/ServiceEventInfo
MARKER_SNAPSHOTS = 6  # panels of markers.png, evenly spaced over the bag
# The hand path drawn per arm kind: (file, title, position columns x, y, their axis names).
HAND_VIEWS = {PLANAR: [('hand_path.png', 'hand path in the X-Z plane', (0, 2), ('X', 'Z'))],
              SPATIAL: [('hand_path_xy.png', 'hand path seen from above (X-Y)', (0, 1), ('X', 'Y')),
                          ('hand_path_xz.png', 'hand path seen from the side (X-Z)', (0, 2), ('X', 'Z'))]}


class PlotError(Exception):
    """Nothing can be plotted from a bag, or not with the arm asked for; the message says why."""


@dataclass
class Segment:
    """Messages recorded while one labelled maneuver ran."""

    name: str
    joints: list = field(default_factory=list)  # (names, positions)
    response: object = None


@dataclass
class Run:
    """What a bag holds, gathered for plotting."""

    times: list = field(default_factory=list)  # joint_states: log time, s
    joint_names: tuple = ()
    positions: list = field(default_factory=list)
    status_times: list = field(default_factory=list)
    weights: list = field(default_factory=list)
    segments: dict = field(default_factory=dict)
    moves: list = field(default_factory=list)  # per answered move_to: (hand position at the start, target), m
    markers: list = field(default_factory=list)  # rrl_node's ~/markers: (log time s, MarkerArray)
    skipped: dict = field(default_factory=dict)  # topic -> why its messages could not be decoded


def _xyz(point):
    return np.array([point.x, point.y, point.z], dtype=float)


def load_run(path):
    """Gather joint_states, status, move_to requests and answers, and labelled maneuvers of a bag."""
    run, segment, t0, target = Run(), None, None, None
    bag = Bag(path)
    for topic, msgtype, stamp, msg in bag.messages():
        t0 = stamp if t0 is None else t0
        t = (stamp - t0) * 1e-9
        if topic == LABEL_TOPIC:
            segment = run.segments.setdefault(msg.data, Segment(msg.data))
        elif msgtype == 'sensor_msgs/msg/JointState' and topic.endswith('joint_states'):
            run.times.append(t)
            run.joint_names = tuple(msg.name)
            run.positions.append(np.asarray(msg.position, dtype=float))
            if segment is not None and segment.response is None:  # from the label to the answer
                segment.joints.append((tuple(msg.name), np.asarray(msg.position, dtype=float)))
        elif msgtype == 'visualization_msgs/msg/MarkerArray':
            run.markers.append((t, msg))
        elif msgtype == 'krpm_interfaces/msg/Status':
            run.status_times.append(t)
            run.weights.append(np.asarray(msg.weights, dtype=float))
        elif msgtype == 'krpm_interfaces/srv/MoveTo_Event':
            if msg.info.event_type == REQUEST_RECEIVED and len(msg.request):
                target = _xyz(msg.request[0].target.position)
            elif msg.info.event_type == RESPONSE_SENT and len(msg.response):
                response = msg.response[0]
                if target is not None and len(response.hand_path):
                    run.moves.append((_xyz(response.hand_path[0].position), target))
                if segment is not None:
                    segment.response = response
    run.skipped = dict(bag.skipped)
    return run


def _arm(name):
    return load_arm(find_arm_file(name))


def arm_for(joint_names):
    """The shipped arm whose joints are these names (the default arm first); PlotError naming them if none is."""
    wanted = set(joint_names)
    files = sorted(package_config('').glob('*.yaml'), key=lambda f: (f.name != DEFAULT_ARM, f.name))
    for path in files:
        try:
            arm = load_arm(path)
        except (OSError, KeyError, TypeError, ValueError):  # (ArmFileError is a ValueError)
            continue  # a node parameter file, not an arm file
        if set(arm.joint_names) == wanted:
            return arm
    raise PlotError(f'no shipped arm file has the joints of the bag ({", ".join(joint_names)}): '
                    'give the arm file with --arm-file')


def trace_of(segment, arm):
    """The Trace of a maneuver: the arm's recorded motion when executed, else the planned trajectory."""
    response = segment.response
    if response is None:
        return None
    maneuver = BY_NAME[segment.name]
    if maneuver.execute and response.success and segment.joints:
        names = segment.joints[0][0]
        index = [names.index(j) for j in arm.joint_names]
        rows = np.array([p[index] for _, p in segment.joints])
        moving = np.flatnonzero(np.abs(rows - rows[0]).max(axis=1) > 1e-9)
        rows = rows[: moving[-1] + 2] if len(moving) else rows[:1]
    else:
        rows = np.array([np.asarray(p.positions, dtype=float) for p in response.trajectory.points])
    hand = np.array([task_vector(arm, forward_kinematics(arm, q)) for q in rows])
    hand[:, 2] = np.degrees(hand[:, 2])
    return Trace(np.degrees(rows), hand, response.position_error, response.orientation_error,
                 response.max_path_deviation, bool(response.success))


def paper_figures(run, out):
    """Figures 2-6, the step-size study and table.md from the labelled maneuvers; returns the files."""
    traces, arms = {}, {}
    for name, segment in run.segments.items():
        if name not in BY_NAME:
            continue
        arm = arms.setdefault(BY_NAME[name].arm_file, _arm(BY_NAME[name].arm_file))
        trace = trace_of(segment, arm)
        if trace is not None:
            traces[name] = trace
    files = []

    def panels(names, title_of):
        return [(traces[n].joints, title_of(BY_NAME[n]), BY_NAME[n].target[:2],
                 f'{"executed" if BY_NAME[n].execute else "planned (passes a limit)"}') for n in names if n in traces]

    krpm4 = arms.get('krpm4.yaml') or _arm('krpm4.yaml')
    groups = [
        ('figure2.png', 'Figure 2: the same hand state (3, 0, 0) from four starts', 'figure2_',
         lambda m: f'start {m.start}'),
        ('figure3.png', 'Figure 3: weight A(2,2) on joint 2, (90,-90,0,0) to (2,0,0)', 'figure3_',
         lambda m: f'A(2,2) = {m.fixed_weights[1]:g}'),
        ('figure5.png', 'Figure 5: joints 3 and 4 near their +-160 limits', 'figure5_',
         lambda m: f'{m.algorithm}'),
        ('figure6.png', 'Figure 6: joint 3 past -180 without avoidance', 'figure6_',
         lambda m: f'{m.algorithm}'),
    ]
    for filename, title, prefix, title_of in groups:
        chosen = panels([n for n in traces if n.startswith(prefix)], title_of)
        if chosen:
            figures.stick_figures(out / filename, krpm4, chosen, title)
            files.append(out / filename)
    fig4 = [(BY_NAME[n].algorithm + ('' if BY_NAME[n].execute else ' (planned)'), traces[n].joints)
            for n in traces if n.startswith('figure4_')]
    if fig4:
        figures.joint_traces(out / 'figure4.png', fig4, 3, limit=-100.0, zone=10.0,
                             title='Figure 4: joint 3, (90, 0, -90, 0) to (3, 0, 0)')
        files.append(out / 'figure4.png')
    steps = [(f's = {BY_NAME[n].steps}', traces[n].hand) for n in traces if n.startswith('steps_')]
    if steps:
        figures.hand_paths(out / 'step_size.png', steps, [(steps[0][1][0], (3.0, 0.0))],
                           title='Step size: hand path for s = 1, 10, 80')
        files.append(out / 'step_size.png')
    if traces:
        (out / 'table.md').write_text(table(traces, run))
        files.append(out / 'table.md')
    return files


def table(traces, run):
    """The markdown table of the maneuvers, with the paper's statement judged on the data."""
    lines = ['| maneuver | figure | algorithm | steps | executed | NR iterations | final hand error (m, rad) '
             '| smallest limit margin (deg) | largest path deviation (m) | the paper says | holds |',
             '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for name, trace in traces.items():
        m = BY_NAME[name]
        response = run.segments[name].response
        margin = np.degrees(min(response.limit_margins)) if len(response.limit_margins) else float('nan')
        held = m.holds(trace, traces)
        lines.append(f'| {name} | {m.figure} | {m.algorithm} | {m.steps} | {"yes" if m.execute else "plan"} '
                     f'| {response.nr_iterations} | {trace.position_error:.2e}, {trace.orientation_error:.2e} '
                     f'| {margin:.2f} | {trace.path_deviation:.4f} | {m.claim} | {"yes" if held else "NO"} |')
    return '\n'.join(lines) + '\n'


def run_figures(run, out, arm):
    """Joint traces, hand path (with the straight line of each move_to) and weights over time, for any bag."""
    files = []
    if run.positions:
        missing = [j for j in arm.joint_names if j not in run.joint_names]
        if missing:
            raise PlotError(f'the bag\'s joint_states have no {", ".join(missing)} of the arm {arm.name} '
                            f'(they name {", ".join(run.joint_names)}): give the right --arm-file')
        index = [run.joint_names.index(j) for j in arm.joint_names]
        q = np.array(run.positions)[:, index]
        figures.time_series(out / 'joints.png', run.times, np.degrees(q), arm.joint_names, 'joint angle (deg)',
                            'joint_states')
        files.append(out / 'joints.png')
        hand = np.array([forward_kinematics(arm, row).position for row in q[:: max(1, len(q) // 2000)]])
        for filename, title, columns, axes in HAND_VIEWS[arm.kind]:
            columns = list(columns)
            lines = [(start[columns], target[columns]) for start, target in run.moves]
            figures.hand_paths(out / filename, [('hand', hand[:, columns])], lines, title, axes)
            files.append(out / filename)
    if run.markers:
        views = [(columns, axes) for _, _, columns, axes in HAND_VIEWS[arm.kind]]
        picks = np.unique(np.linspace(0, len(run.markers) - 1, MARKER_SNAPSHOTS).round().astype(int))
        figures.marker_views(out / 'markers.png', [run.markers[i] for i in picks], views[-1],
                             f'~/markers of {arm.name} (links, joints by weight and limit margin, trail, '
                             'move_to target and plan, limit zones)')
        files.append(out / 'markers.png')
    if run.weights:
        figures.time_series(out / 'weights.png', run.status_times, np.array(run.weights), arm.joint_names,
                            'weight A_ii', 'weights of the reach-avoidance algorithm (~/status)')
        files.append(out / 'weights.png')
    return files


def plot(bag, out, arm_file=None, notes=None):
    """Make every figure the bag allows into `out`; returns the files written.

    arm_file None: the shipped arm whose joints the bag's joint_states name.
    notes (a list), when given, gets a sentence for each thing not plotted and why.
    Raises PlotError when nothing can be plotted, saying why.
    """
    out = Path(out)
    run = load_run(bag)
    said = [f'{topic} skipped: {why}' for topic, why in run.skipped.items()]
    if not run.positions:
        raise PlotError('; '.join(['the bag has no sensor_msgs/msg/JointState on a joint_states topic: no joint '
                                   'traces, hand path or figures to draw'] + said))
    arm = _arm(arm_file) if arm_file else arm_for(run.joint_names)
    if not run.weights:
        said.append('no krpm_interfaces/msg/Status messages (rrl_node\'s ~/status): no weights plot')
    if not run.moves:
        said.append('no answered move_to service events: the hand path has no straight reference line')
    if notes is not None:
        notes += said
    out.mkdir(parents=True, exist_ok=True)
    return run_figures(run, out, arm) + paper_figures(run, out)
