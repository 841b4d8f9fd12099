"""Figures drawn as the paper draws them (matplotlib, no ROS): stick figures, joint traces, hand paths, and
rrl_node's ~/markers as a 3D panel would show them (from a bag's decoded messages)."""

import matplotlib

matplotlib.use('Agg')  # files only: no display needed

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402
import numpy as np  # noqa: E402

from krpm_ros.core.kinematics import joint_positions  # noqa: E402

START, END, BETWEEN = '#1f77b4', '#d62728', '#b0b0b0'


def _save(fig, ax, path, xlabel, ylabel, title):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_arm(ax, arm, joints_deg, title, target=None, intermediate=6, limit_note='', balls=()):
    """The arm as a stick figure in the X-Z plane: start (blue), end (red), a few positions
    between (grey), the hand path (dashed), the target (x) and obstacles `balls` ((x, z, radius), m)."""
    rows = np.radians(np.asarray(joints_deg))
    picks = np.unique(np.linspace(0, len(rows) - 1, intermediate + 2).round().astype(int))[1:-1]
    for i in picks:
        p = joint_positions(arm, rows[i])
        ax.plot(p[:, 0], p[:, 2], '-o', color=BETWEEN, lw=1, ms=2)
    for row, color, label in ((rows[0], START, 'start'), (rows[-1], END, 'end')):
        p = joint_positions(arm, row)
        ax.plot(p[:, 0], p[:, 2], '-o', color=color, lw=2.5, ms=4, label=label)
    hand = np.array([joint_positions(arm, q)[-1] for q in rows])
    ax.plot(hand[:, 0], hand[:, 2], '--', color='k', lw=1, label='hand path')
    if target is not None:
        ax.plot([target[0]], [target[1]], 'x', color='k', ms=10, mew=2, label='target')
    for k, (x, z, radius) in enumerate(balls):
        ax.add_patch(plt.Circle((x, z), radius, color='tab:orange', alpha=0.6, label='obstacle' if k == 0 else None))
    ax.plot([0], [0], 's', color='k', ms=6)
    ax.set_title(title + (f'\n{limit_note}' if limit_note else ''), fontsize=9)
    ax.set_aspect('equal')
    ax.set_xlabel('X (m)')
    ax.set_ylabel('Z (m)')
    ax.grid(alpha=0.3)


def stick_figures(path, arm, panels, suptitle, balls=()):
    """A row of stick-figure panels [(joints_deg, title, target, note)] saved to `path`, each with `balls`."""
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4.6), squeeze=False)
    for ax, (joints, title, target, note) in zip(axes[0], panels):
        draw_arm(ax, arm, joints, title, target, limit_note=note, balls=balls)
    axes[0][0].legend(fontsize=7, loc='best')
    fig.suptitle(suptitle)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def joint_traces(path, traces, joint, limit=None, zone=None, title=''):
    """Joint `joint` (1-based) over the maneuver for several runs [(label, joints_deg)], with the
    reach limit and its tolerance zone drawn."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for label, joints in traces:
        joints = np.asarray(joints)
        ax.plot(np.linspace(0, 100, len(joints)), joints[:, joint - 1], lw=2, label=label)
    if limit is not None:
        ax.axhline(limit, color='k', lw=1.5, label=f'reach limit {limit:g} deg')
    if zone is not None:
        ax.axhspan(limit, limit + zone, color='orange', alpha=0.2, label=f'tolerance zone {zone:g} deg')
    _save(fig, ax, path, 'progress of the maneuver (%)', f'joint {joint} (deg)', title)


def hand_paths(path, paths, lines, title='', axes=('X', 'Z')):
    """Hand paths [(label, hand (k, >=2))] in the plane of `axes` (their names), with a straight line
    (start, target) for each move [(start, target)] and its target marked."""
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    for i, (start, target) in enumerate(lines):
        ax.plot([start[0], target[0]], [start[1], target[1]], 'k-', lw=1, label='straight line' if i == 0 else None)
        ax.plot([target[0]], [target[1]], 'x', color='k', ms=10, mew=2)
    for label, hand in paths:
        hand = np.asarray(hand)
        ax.plot(hand[:, 0], hand[:, 1], '.-', lw=1.2, ms=4, label=label)
    ax.set_aspect('equal', adjustable='datalim')  # a path along one axis keeps a readable box
    _save(fig, ax, path, f'{axes[0]} (m)', f'{axes[1]} (m)', title)


def time_series(path, t, series, names, ylabel, title=''):
    """Lines over time: series (k, n) with one name per column."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for column, name in zip(np.asarray(series).T, names):
        ax.plot(t, column, lw=1.2, label=name)
    _save(fig, ax, path, 'time (s)', ylabel, title)


def jerk_comparison(path, runs, joint, limit, jerk_limit, window, title=''):
    """Joint `joint` (1-based) over each run's progress, and its commanded jerk over time, for runs
    [(label, joints_deg (k, n), jerk times (m,), jerk (m, n))] (the jerk estimated over `window` s), with the
    reach and jerk limits drawn."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 7.0))
    for label, joints, times, jerk in runs:
        line, = top.plot(np.linspace(0, 100, len(joints)), np.asarray(joints)[:, joint - 1], lw=2, label=label)
        if len(times):
            bottom.plot(np.asarray(times) - times[0], np.abs(jerk).max(axis=1), lw=1.2, color=line.get_color(),
                        label=label)
    top.axhline(limit, color='k', lw=1.5, label=f'reach limit {limit:g} deg')
    bottom.axhline(jerk_limit, color='k', lw=1.5, ls='--', label=f'jerk limit {jerk_limit:g} rad/s^3')
    bottom.set_yscale('symlog', linthresh=jerk_limit)
    top.set_xlabel('progress of the maneuver (%)')
    top.set_ylabel(f'joint {joint} (deg)')
    top.set_title(title)
    top.grid(alpha=0.3)
    top.legend(fontsize=8)
    _save(fig, bottom, path, 'time from the first command (s)', 'largest |jerk| of a joint (rad/s^3)',
          f'commanded jerk (~/joint_command, slope of the acceleration over {window * 1000:.0f} ms)')


def spatial_moves(path, arm, runs, target, title=''):
    """A spatial arm's moves [(label, joints_deg (k, n))] to one target position: the hand paths from above
    (X-Y) and from the side (X-Z) with the straight line, and how close the nearest joint came to a reach
    limit (degrees of margin: below 0 it passed one)."""
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.5))
    for label, joints in runs:
        q = np.radians(np.asarray(joints))
        hand = np.array([joint_positions(arm, row)[-1] for row in q])
        for ax, (a, b) in zip(axes[:2], ((0, 1), (0, 2))):
            line, = ax.plot(hand[:, a], hand[:, b], '.-', lw=1.2, ms=3, label=label)
        margin = np.degrees(np.minimum(q - arm.lower, arm.upper - q).min(axis=1))
        axes[2].plot(np.linspace(0, 100, len(q)), margin, lw=2, color=line.get_color(), label=label)
    start = joint_positions(arm, np.radians(np.asarray(runs[0][1])[0]))[-1]
    for ax, (a, b), names in zip(axes[:2], ((0, 1), (0, 2)), (('X', 'Y'), ('X', 'Z'))):
        ax.plot([start[a], target[a]], [start[b], target[b]], 'k-', lw=1, label='straight line')
        ax.plot([target[a]], [target[b]], 'x', color='k', ms=10, mew=2, label='target')
        ax.set_aspect('equal', adjustable='datalim')
        ax.set_xlabel(f'{names[0]} (m)')
        ax.set_ylabel(f'{names[1]} (m)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[2].axhline(0.0, color='k', lw=1.5, label='reach limit')
    axes[0].set_title('hand path from above')
    axes[1].set_title('from the side')
    fig.suptitle(title)
    _save(fig, axes[2], path, 'progress of the maneuver (%)', 'nearest joint\'s limit margin (deg)',
          'the joint nearest its limit')


def _marker_colours(marker, k):
    """(k, 4) RGBA of a decoded visualization_msgs/Marker: its per-point colours, else its one colour."""
    if len(marker.colors) == k:
        return np.array([(c.r, c.g, c.b, c.a) for c in marker.colors])
    c = marker.color
    return np.tile((c.r, c.g, c.b, c.a), (k, 1))


def draw_markers(ax, markers, columns):
    """Draw decoded visualization_msgs/Marker messages (line strips, sphere lists, triangle lists) on `ax`,
    projected on the base-frame axes `columns`."""
    for marker in markers:
        if marker.action == marker.DELETE or not len(marker.points):
            continue
        points = np.array([(p.x, p.y, p.z) for p in marker.points])[:, list(columns)]
        colours = _marker_colours(marker, len(points))
        if marker.type == marker.LINE_STRIP:
            ax.plot(points[:, 0], points[:, 1], '-', color=colours[0], lw=2 if marker.ns == 'links' else 1.2,
                    label=marker.ns)
        elif marker.type == marker.SPHERE_LIST:
            ax.scatter(points[:, 0], points[:, 1], c=colours, s=60 if marker.ns == 'target' else 30,
                       marker='*' if marker.ns == 'target' else 'o', edgecolors='k', linewidths=0.5, zorder=3,
                       label=marker.ns)
        elif marker.type == marker.TRIANGLE_LIST:
            for i in range(0, len(points) - 2, 3):
                ax.add_patch(Polygon(points[i:i + 3], closed=True, facecolor=colours[i], edgecolor='none'))
            ax.plot([], [], 's', color=colours[0], label=marker.ns)


def marker_views(path, snapshots, view, suptitle):
    """Panels of recorded ~/markers [(time s, MarkerArray)] in one view ((columns, axis names)), saved to `path`."""
    columns, names = view
    rows = (len(snapshots) + 2) // 3
    fig, axes = plt.subplots(rows, min(3, len(snapshots)), figsize=(4.2 * min(3, len(snapshots)), 3.8 * rows),
                             squeeze=False)
    for ax in axes.flat[len(snapshots):]:
        ax.set_visible(False)
    for ax, (t, array) in zip(axes.flat, snapshots):
        draw_markers(ax, array.markers, columns)
        ax.set_title(f't = {t:.1f} s', fontsize=9)
        ax.set_aspect('equal')
        ax.autoscale_view()
        ax.set_xlabel(f'{names[0]} (m)')
        ax.set_ylabel(f'{names[1]} (m)')
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=6, loc='best')
    fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
