"""What rrl_node's ~/markers draws, as plain shapes (no ROS): the arm, its joints coloured by weight and
limit margin, the hand's trail, the move_to target and planned hand path, the planar arm's limit zones, the
scene's obstacles.

The node turns each Shape into a visualization_msgs/Marker (RViz, Foxglove's 3D panel); the demo draws
the same shapes with matplotlib from a recorded bag.  All points are in the arm's base frame, m.
"""

from collections import deque
from dataclasses import dataclass

import numpy as np

from krpm_ros.core.arm import PLANAR, Arm
from krpm_ros.core.collision import BOX, CYLINDER, SPHERE
from krpm_ros.core.kinematics import chain_frames, joint_positions

LINE_STRIP, SPHERES, TRIANGLES = 'line_strip', 'spheres', 'triangles'
SOLIDS = {BOX: 'cube', SPHERE: 'sphere', CYLINDER: 'cylinder'}  # one solid at a pose: an obstacle's primitive
WEIGHT_RED = 100.0  # A_ii drawn fully red: the paper's ABIG (Figure 4)
LINK_GREY = (0.6, 0.6, 0.65, 1.0)
TRAIL_BLUE = (0.2, 0.5, 1.0, 0.8)
PATH_VIOLET = (0.7, 0.3, 0.9, 0.9)
TARGET_ORANGE = (1.0, 0.6, 0.0, 1.0)
ZONE_RED = (1.0, 0.1, 0.1, 0.35)
OBSTACLE_AMBER = (0.9, 0.5, 0.1, 0.5)
ZONE_SEGMENTS = 12  # triangles of a limit zone's fan


@dataclass
class Shape:
    """One marker: points (k, 3), one colour (4,) or one per point (k, 4), RGBA in 0..1, and a size, m
    (line width, sphere diameter).  A solid (SOLIDS) is one point, its centre, with its rotation (3, 3) and
    its extent along its own axes (3,), m (a cylinder's axis is z)."""

    name: str
    kind: str
    points: np.ndarray
    colors: np.ndarray
    size: float
    rotation: np.ndarray = None
    extent: tuple = ()


def obstacle_shapes(arm: Arm, q: np.ndarray, obstacles) -> list[Shape]:
    """The scene's obstacles (core.collision.Obstacle), placed in the base frame at joint angles q.

    Args:
        arm: the arm (an obstacle may be fixed in a frame of its chain).
        q: (n,) joint angles, rad.
        obstacles: the Obstacles.
    Returns:
        A solid Shape per obstacle, named 'obstacles'.
    """
    rotations, origins = chain_frames(arm, q)
    shapes = []
    for o in obstacles:
        R = rotations[o.frame]
        d = o.dimensions
        extent = d if o.shape == BOX else (2 * d[0],) * 3 if o.shape == SPHERE else (2 * d[1], 2 * d[1], d[0])
        shapes.append(Shape('obstacles', SOLIDS[o.shape], (origins[o.frame] + R @ o.centre)[None],
                            np.array(OBSTACLE_AMBER), 1.0, R @ o.rotation, tuple(extent)))
    return shapes


def joint_colours(weights: np.ndarray, margins: np.ndarray, zone: float) -> np.ndarray:
    """A colour per joint from green (A_ii = 1, far from its limits) to red.

    red_i = max(log A_ii / log WEIGHT_RED, 1 - margin_i / zone), clipped to 0..1: red when the
    weight reaches the paper's ABIG or the joint reaches its limit, whichever comes first.

    Args:
        weights: (n,) the diagonal of A.
        margins: (n,) distance of each joint to its nearer reach limit, rad.
        zone: rad, the margin below which a joint turns red-ward (the `tolerance` parameter).
    Returns:
        (n, 4) RGBA.
    """
    by_weight = np.log(np.maximum(weights, 1.0)) / np.log(WEIGHT_RED)
    by_margin = 1.0 - np.asarray(margins, dtype=float) / max(zone, 1e-9)
    red = np.clip(np.maximum(by_weight, by_margin), 0.0, 1.0)
    return np.column_stack([red, 1.0 - red, np.zeros_like(red), np.ones_like(red)])


def limit_zones(arm: Arm, q: np.ndarray, radius: float) -> np.ndarray:
    """The angles a planar arm's joints cannot reach, as fans in the X-Z plane at each joint.

    Link k points at phi_k = q_1 + ... + q_k (direction (cos phi, 0, -sin phi), eq. 1), so joint
    k's forbidden sector is phi_{k-1} + (upper_k .. lower_k + 2 pi).

    Args:
        arm: a planar arm (a spatial one has none drawn).
        q: (n,) joint angles, rad.
        radius: m, the fans' radius.
    Returns:
        (3 * n * ZONE_SEGMENTS, 3) triangle corners (empty for a spatial arm or joints without limits).
    """
    if arm.kind != PLANAR:
        return np.zeros((0, 3))
    points, before = joint_positions(arm, q)[:-1], np.concatenate([[0.0], np.cumsum(q)[:-1]])
    triangles = []
    for centre, phi, low, high in zip(points, before, arm.lower, arm.upper):
        if not (np.isfinite(low) and np.isfinite(high)) or high - low >= 2.0 * np.pi:
            continue
        angles = phi + np.linspace(high, low + 2.0 * np.pi, ZONE_SEGMENTS + 1)
        rim = centre + radius * np.column_stack([np.cos(angles), np.zeros_like(angles), -np.sin(angles)])
        for a, b in zip(rim[:-1], rim[1:]):
            triangles += [centre, a, b]
    return np.array(triangles).reshape(-1, 3)


class Trail:
    """The hand's recent positions, one kept per `spacing` of motion, at most `length`."""

    def __init__(self, length: int = 200, spacing: float = 0.01):
        self.points, self.spacing = deque(maxlen=length), spacing

    def add(self, position: np.ndarray) -> None:
        """Keep `position` (3,) when it is `spacing` from the last kept one."""
        if not self.points or np.linalg.norm(position - self.points[-1]) >= self.spacing:
            self.points.append(np.array(position, dtype=float))


def scene(arm: Arm, q: np.ndarray, weights: np.ndarray, margins: np.ndarray, zone: float,
          trail: np.ndarray = (), target: np.ndarray | None = None, plan: np.ndarray = ()) -> list[Shape]:
    """The shapes of ~/markers.

    Args:
        arm: the arm.
        q: (n,) joint angles, rad.
        weights, margins: (n,) the diagonal of A and the limit margins, rad (~/status's).
        zone: rad, the margin where a joint's colour turns (joint_colours).
        trail: (k, 3) the hand's recent positions.
        target: (3,) the last move_to target, or None.
        plan: (s + 1, 3) the hand path of the last move_to plan.
    Returns:
        The shapes, always the same names in the same order (empty points where there is nothing).
    """
    chain = joint_positions(arm, q)
    size = 0.05 * arm.reach() / max(arm.n, 1)
    empty = np.zeros((0, 3))
    return [
        Shape('links', LINE_STRIP, chain, np.array(LINK_GREY), 0.4 * size),
        Shape('joints', SPHERES, chain[:-1], joint_colours(weights, margins, zone), 1.5 * size),
        Shape('trail', LINE_STRIP, np.asarray(trail, dtype=float).reshape(-1, 3), np.array(TRAIL_BLUE), 0.2 * size),
        Shape('plan', LINE_STRIP, np.asarray(plan, dtype=float).reshape(-1, 3), np.array(PATH_VIOLET), 0.2 * size),
        Shape('target', SPHERES, empty if target is None else np.reshape(target, (1, 3)), np.array(TARGET_ORANGE),
              2.0 * size),
        Shape('limit_zones', TRIANGLES, limit_zones(arm, q, 4.0 * size), np.array(ZONE_RED), 1.0),
    ]
