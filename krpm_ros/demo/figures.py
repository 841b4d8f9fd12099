"""Figures drawn as the paper draws them (matplotlib, no ROS): stick figures, joint traces, hand paths."""

import matplotlib

matplotlib.use('Agg')  # files only: no display needed

import matplotlib.pyplot as plt  # noqa: E402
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


def draw_arm(ax, arm, joints_deg, title, target=None, intermediate=6, limit_note=''):
    """The arm as a stick figure in the X-Z plane: start (blue), end (red), a few positions
    between (grey), the hand path (dashed) and the target (x)."""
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
    ax.plot([0], [0], 's', color='k', ms=6)
    ax.set_title(title + (f'\n{limit_note}' if limit_note else ''), fontsize=9)
    ax.set_aspect('equal')
    ax.set_xlabel('X (m)')
    ax.set_ylabel('Z (m)')
    ax.grid(alpha=0.3)


def stick_figures(path, arm, panels, suptitle):
    """A row of stick-figure panels [(joints_deg, title, target, note)] saved to `path`."""
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4.6), squeeze=False)
    for ax, (joints, title, target, note) in zip(axes[0], panels):
        draw_arm(ax, arm, joints, title, target, limit_note=note)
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
