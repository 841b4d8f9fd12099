"""Figures and a table from a bag recorded from krpm_ros nodes (the library behind plot_bag).

Any bag with joint_states gives joint traces, the hand path, (with
rrl_node's ~/status) the weights A over time and (with its ~/markers) what
RViz or Foxglove showed, drawn offscreen, for each arm it drives.  A bag of the demo
(maneuvers labelled on /krpm_demo/maneuver) also gives the paper's Figures 2 to 6, the
step-size study, Figure 4 with and without jerk limits (the commanded jerk from ~/joint_command),
the Panda's full pose against its position only, the twist past a ball with and without the redundancy's
avoidance, and table.md, judged from the recorded data.
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from krpm_ros.demo import figures
from krpm_ros.core.arm import PLANAR, SPATIAL
from krpm_ros.core.arm_file import DEFAULT_ARM, find_arm_file, load_arm, package_config
from krpm_ros.core.collision import SPHERE, CollisionModel, obstacles_from
from krpm_ros.core.goal_move import limit_margins
from krpm_ros.bag.reader import Bag
from krpm_ros.core.kinematics import forward_kinematics, task_vector
from krpm_ros.core.rotations import rotation_vector
from krpm_ros.demo.maneuvers import BY_NAME, FIG4_JERK, JERK_WINDOW, Trace, commanded_jerk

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
    commands: list = field(default_factory=list)  # rrl_node's ~/joint_command: (stamp s, rates)
    response: object = None


@dataclass
class ArmRecord:
    """What a bag holds of one arm (the messages naming its joints), in the order its first message named them."""

    joint_names: tuple
    times: list = field(default_factory=list)  # joint_states: log time, s
    positions: list = field(default_factory=list)
    status_times: list = field(default_factory=list)
    weights: list = field(default_factory=list)
    moves: list = field(default_factory=list)  # per answered move_to: (hand position at the start, target), m


@dataclass
class Run:
    """What a bag holds, gathered for plotting: per arm (keyed by the set of its joint names), the labelled
    maneuvers, and the markers."""

    arms: dict = field(default_factory=dict)
    segments: dict = field(default_factory=dict)
    markers: list = field(default_factory=list)  # rrl_node's ~/markers: (log time s, MarkerArray)
    skipped: dict = field(default_factory=dict)  # topic -> why its messages could not be decoded


def _xyz(point):
    return np.array([point.x, point.y, point.z], dtype=float)


def _in_order(run, names, values):
    """The ArmRecord of the joints `names`, and `values` (one per name) in its order."""
    record = run.arms.setdefault(frozenset(names), ArmRecord(tuple(names)))
    values = np.asarray(values, dtype=float)
    if record.joint_names != tuple(names):
        values = values[[names.index(j) for j in record.joint_names]]
    return record, values


def load_run(path):
    """Gather joint_states, status, move_to requests and answers, and labelled maneuvers of a bag."""
    run, segment, t0, target, record = Run(), None, None, None, None
    bag = Bag(path)
    for topic, msgtype, stamp, msg in bag.messages():
        t0 = stamp if t0 is None else t0
        t = (stamp - t0) * 1e-9
        if topic == LABEL_TOPIC:  # a maneuver's name; '' ends a twist maneuver (a move_to ends with its answer)
            segment = run.segments.setdefault(msg.data, Segment(msg.data)) if msg.data else None
        elif msgtype == 'sensor_msgs/msg/JointState' and topic.endswith('joint_states'):
            record, positions = _in_order(run, list(msg.name), msg.position)
            record.times.append(t)
            record.positions.append(positions)
            if segment is not None and segment.response is None:  # from the label to the answer
                segment.joints.append((tuple(msg.name), np.asarray(msg.position, dtype=float)))
        elif msgtype == 'sensor_msgs/msg/JointState' and topic.endswith('joint_command'):
            if segment is not None and segment.response is None:
                segment.commands.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                                         np.asarray(msg.velocity, dtype=float)))
        elif msgtype == 'visualization_msgs/msg/MarkerArray':
            run.markers.append((t, msg))
        elif msgtype == 'krpm_interfaces/msg/Status':
            status, weights = _in_order(run, list(msg.joint_names), msg.weights)
            status.status_times.append(t)
            status.weights.append(weights)
        elif msgtype == 'krpm_interfaces/srv/MoveTo_Event':
            if msg.info.event_type == REQUEST_RECEIVED and len(msg.request):
                target = _xyz(msg.request[0].target.position)
            elif msg.info.event_type == RESPONSE_SENT and len(msg.response):
                response = msg.response[0]
                if target is not None and len(response.hand_path) and record is not None:
                    record.moves.append((_xyz(response.hand_path[0].position), target))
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
    maneuver = BY_NAME[segment.name]
    if maneuver.twist:
        return twist_trace(segment, arm, maneuver)
    response = segment.response
    if response is None:
        return None
    if maneuver.execute and response.success and segment.joints:
        rows = _executed(segment, arm)
    else:
        rows = np.array([np.asarray(p.positions, dtype=float) for p in response.trajectory.points])
    hand, turn = _hand(arm, rows)
    commands = segment.commands if maneuver.execute else []
    return Trace(np.degrees(rows), hand, response.position_error, response.orientation_error,
                 response.max_path_deviation, bool(response.success),
                 np.array([t for t, _ in commands]), np.array([w for _, w in commands]).reshape(len(commands), arm.n),
                 turn, float(np.degrees(min(response.limit_margins, default=np.nan))))


def _executed(segment, arm):
    """(k, n) joint angles, rad, the arm went through in a segment, up to the row after it last moved."""
    names = segment.joints[0][0]
    index = [names.index(j) for j in arm.joint_names]
    rows = np.array([p[index] for _, p in segment.joints])
    moving = np.flatnonzero(np.abs(rows - rows[0]).max(axis=1) > 1e-9)
    return rows[: moving[-1] + 2] if len(moving) else rows[:1]


def _hand(arm, rows):
    """The hand along joint angles `rows` (planar: X, Z, P deg; spatial: positions), and how far it turned, deg."""
    poses = [forward_kinematics(arm, q) for q in rows]
    if arm.kind == PLANAR:
        hand = np.array([task_vector(arm, pose) for pose in poses])
        hand[:, 2] = np.degrees(hand[:, 2])
        return hand, 0.0
    hand = np.array([pose.position for pose in poses])
    return hand, float(np.degrees(np.linalg.norm(rotation_vector(poses[0].rotation.T @ poses[-1].rotation))))


def twist_trace(segment, arm, maneuver):
    """The Trace of a twist maneuver (None with no joint_states): the share of the commanded hand path done,
    the hand's largest distance from the twist's line and the arm's smallest distance to the ball, by the
    collision model rrl_node checks with (core/collision.py).  No move_to: no hand error or margin."""
    if not segment.joints:
        return None
    rows = _executed(segment, arm)
    hand, turn = _hand(arm, rows)
    position = [0, 2] if arm.kind == PLANAR else [0, 1, 2]
    line = np.asarray(maneuver.twist, dtype=float)[: len(position)] * maneuver.seconds
    travelled = hand[:, position] - hand[0, position]
    along = travelled @ line / (line @ line)
    off_line = np.linalg.norm(travelled - along[:, None] * line, axis=1)
    clearance = np.nan
    if maneuver.obstacle:
        centre, radius = maneuver.obstacle
        model = CollisionModel(arm)
        obstacles, problem = obstacles_from(arm, 'ball', '', [(SPHERE, (radius,))],
                                            [(centre, (0.0, 0.0, 0.0, 1.0))])
        if problem:
            raise PlotError(f'{maneuver.name}: {problem}')
        model.scene(obstacles)
        clearance = min(model.proximity(q).distances[len(model.pairs):].min() for q in rows)
    return Trace(np.degrees(rows), hand, np.nan, np.nan, float(off_line.max()), True, turn=turn,
                 margin=float(np.degrees(limit_margins(arm, rows).min())), completed=float(along[-1]),
                 clearance=float(clearance))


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
            for n in traces if n.startswith('figure4_') and BY_NAME[n].arm_node == '']
    if fig4:
        figures.joint_traces(out / 'figure4.png', fig4, 3, limit=-100.0, zone=10.0,
                             title='Figure 4: joint 3, (90, 0, -90, 0) to (3, 0, 0)')
        files.append(out / 'figure4.png')
    jerk = [(_jerk_label(BY_NAME[n]), traces[n].joints, *commanded_jerk(traces[n].command_times, traces[n].commands))
            for n in traces if n.startswith('figure4_sim_')]
    if jerk:
        figures.jerk_comparison(out / 'figure4_jerk.png', jerk, 3, -100.0, FIG4_JERK, JERK_WINDOW,
                                'Figure 4 on the simulated arm: joint 3, with and without jerk limits')
        files.append(out / 'figure4_jerk.png')
    spatial = [n for n in traces if n.startswith('panda_')]
    if spatial:
        m = BY_NAME[spatial[0]]
        runs = [(f'{BY_NAME[n].task_axes or "full pose"}' + ('' if BY_NAME[n].execute else ' (planned)'),
                 traces[n].joints) for n in spatial]
        figures.spatial_moves(out / 'task_axes.png', arms[m.arm_file], runs, m.target,
                              f'{m.figure}: the Panda to {m.target} m, the full pose or the position only')
        files.append(out / 'task_axes.png')
    passing = [n for n in traces if BY_NAME[n].twist and BY_NAME[n].obstacle]
    if passing:
        (x, _, z), radius = BY_NAME[passing[0]].obstacle
        chosen = [(traces[n].joints, f'collision_avoidance {dict(BY_NAME[n].settings)["collision_avoidance"]}',
                   None, f'{traces[n].completed:.0%} of the hand path, closest {1e3 * traces[n].clearance:.0f} mm')
                  for n in passing]
        twist = BY_NAME[passing[0]].twist
        figures.stick_figures(out / 'collision.png', krpm4, chosen, f'A twist (X {twist[0]:g} m/s for '
                              f'{BY_NAME[passing[0]].seconds:g} s) that brings the arm onto a ball', [(x, z, radius)])
        files.append(out / 'collision.png')
    steps = [(f's = {BY_NAME[n].steps}', traces[n].hand) for n in traces if n.startswith('steps_')]
    if steps:
        figures.hand_paths(out / 'step_size.png', steps, [(steps[0][1][0], (3.0, 0.0))],
                           title='Step size: hand path for s = 1, 10, 80')
        files.append(out / 'step_size.png')
    if traces:
        (out / 'table.md').write_text(table(traces, run))
        files.append(out / 'table.md')
    return files


def _jerk_label(maneuver):
    settings = dict(maneuver.settings)
    return f'jerk limits {settings["jerk_limits"][0]:g} rad/s^3' if 'jerk_limits' in settings else 'acceleration only'


def table(traces, run):
    """The markdown table of the maneuvers, with the paper's statement judged on the data."""
    lines = ['| maneuver | figure | algorithm | steps | executed | NR iterations | final hand error (m, rad) '
             '| smallest limit margin (deg) | largest path deviation (m) | hand path done | closest to an obstacle (m) '
             '| the paper says | holds |',
             '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for name, trace in traces.items():
        m = BY_NAME[name]
        held = 'yes' if m.holds(trace, traces) else 'NO'
        if m.twist:
            lines.append(f'| {name} | {m.figure} | {m.algorithm} | - | twist | - | - | {trace.margin:.2f} '
                         f'| {trace.path_deviation:.4f} | {trace.completed:.0%} | {trace.clearance:.4f} | {m.claim} '
                         f'| {held} |')
            continue
        response = run.segments[name].response
        margin = np.degrees(min(response.limit_margins)) if len(response.limit_margins) else float('nan')
        lines.append(f'| {name} | {m.figure} | {m.algorithm} | {m.steps} | {"yes" if m.execute else "plan"} '
                     f'| {response.nr_iterations} | {trace.position_error:.2e}, {trace.orientation_error:.2e} '
                     f'| {margin:.2f} | {trace.path_deviation:.4f} | - | - | {m.claim} | {held} |')
    return '\n'.join(lines) + '\n'


def run_figures(record, out, arm, prefix='', markers=()):
    """Joint traces, hand path (with the straight line of each move_to), weights over time and the markers,
    of one arm's record of any bag; file names start with `prefix`."""
    files = []
    index = [record.joint_names.index(j) for j in arm.joint_names]
    q = np.array(record.positions)[:, index]
    figures.time_series(out / f'{prefix}joints.png', record.times, np.degrees(q), arm.joint_names,
                        'joint angle (deg)', 'joint_states')
    files.append(out / f'{prefix}joints.png')
    hand = np.array([forward_kinematics(arm, row).position for row in q[:: max(1, len(q) // 2000)]])
    for filename, title, columns, axes in HAND_VIEWS[arm.kind]:
        columns = list(columns)
        lines = [(start[columns], target[columns]) for start, target in record.moves]
        figures.hand_paths(out / f'{prefix}{filename}', [('hand', hand[:, columns])], lines, title, axes)
        files.append(out / f'{prefix}{filename}')
    if markers:
        views = [(columns, axes) for _, _, columns, axes in HAND_VIEWS[arm.kind]]
        picks = np.unique(np.linspace(0, len(markers) - 1, MARKER_SNAPSHOTS).round().astype(int))
        figures.marker_views(out / f'{prefix}markers.png', [markers[i] for i in picks], views[-1],
                             f'~/markers of {arm.name} (links, joints by weight and limit margin, trail, '
                             'move_to target and plan, limit zones)')
        files.append(out / f'{prefix}markers.png')
    if record.weights:
        index = [record.joint_names.index(j) for j in arm.joint_names]
        figures.time_series(out / f'{prefix}weights.png', record.status_times, np.array(record.weights)[:, index],
                            arm.joint_names, 'weight A_ii', 'weights of the reach-avoidance algorithm (~/status)')
        files.append(out / f'{prefix}weights.png')
    return files


def plot(bag, out, arm_file=None, notes=None):
    """Make every figure the bag allows into `out`; returns the files written.

    arm_file None: each shipped arm whose joints the bag's joint_states name (the first one's files
    unprefixed, the others' named after their arm, e.g. panda_joints.png); else that arm's.
    notes (a list), when given, gets a sentence for each thing not plotted and why.
    Raises PlotError when nothing can be plotted, saying why.
    """
    out = Path(out)
    run = load_run(bag)
    said = [f'{topic} skipped: {why}' for topic, why in run.skipped.items()]
    recorded = [r for r in run.arms.values() if r.positions]
    if not recorded:
        raise PlotError('; '.join(['the bag has no sensor_msgs/msg/JointState on a joint_states topic: no joint '
                                   'traces, hand path or figures to draw'] + said))
    if arm_file:
        arm = _arm(arm_file)
        matched = [(r, arm) for r in recorded if set(arm.joint_names) <= set(r.joint_names)][:1]
        if not matched:
            named = '; '.join(', '.join(r.joint_names) for r in recorded)
            raise PlotError(f'the bag\'s joint_states have no {", ".join(arm.joint_names)} of the arm {arm.name} '
                            f'(they name {named}): give the right --arm-file')
    else:
        matched, unknown = [], []
        for record in recorded:
            try:
                matched.append((record, arm_for(record.joint_names)))
            except PlotError as e:
                unknown.append(str(e))
        if not matched:
            raise PlotError('; '.join(unknown))
        said += unknown
    for record, arm in matched:
        if not record.weights:
            said.append(f'no krpm_interfaces/msg/Status messages (rrl_node\'s ~/status) for {arm.name}: '
                        'no weights plot')
        if not record.moves:
            said.append(f'no answered move_to service events for {arm.name}: the hand path has no straight '
                        'reference line')
    if notes is not None:
        notes += said
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for k, (record, arm) in enumerate(matched):
        files += run_figures(record, out, arm, '' if k == 0 else f'{arm.name}_', run.markers if k == 0 else ())
    return files + paper_figures(run, out)
