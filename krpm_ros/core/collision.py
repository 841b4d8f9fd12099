"""Collision geometry and distances: the arm's capsules, the scene's primitives, their closest points and the
rate at which the joints close each gap.

The arm is capsules (core/arm.py Capsule), each fixed in a frame of the chain; an obstacle is one of
shape_msgs/SolidPrimitive's BOX, SPHERE or CYLINDER, fixed in a frame of the chain or the base.  Distances:

    capsule-capsule:    d = |c1 - c2| - r1 - r2, c1 and c2 the closest points of the two segments
                        (Ericson, Real-Time Collision Detection, 2005, 5.1.9);
    capsule-primitive:  d = min_t sd(a + t (b - a)) - r, sd the primitive's signed distance, which is convex,
                        so its minimum over the segment is a golden-section search (closed form for a sphere).

A negative d is a penetration depth for a sphere or a box face, a lower bound otherwise: what matters in the
loop is that it is below zero.  Pairs whose bounding spheres are farther apart than a cutoff are not computed:
their d is reported as that lower bound.

The rate of change of a distance with the joint rates w is g w, with (the closest points held on their
bodies; n the unit normal from b to a)

    g = n^T (J_a(p_a) - J_b(p_b)),    J_x(p) column j = z_j x (p - o_j) for a joint j that moves x, else 0,

the row of the distance's Jacobian that Maciejewski and Klein (1985, "Obstacle avoidance for kinematically
redundant manipulators in dynamically varying environments") drive with the null space of the task.
An extension of the paper, which has no obstacles.
"""

import math
from dataclasses import dataclass, replace
from typing import NamedTuple, Sequence

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.frames import frame_index
from krpm_ros.core.kernels import as_floats, compiled
from krpm_ros.core.kinematics import chain_frames, chain_frames_kernel, mul3_kernel
from krpm_ros.core.rotations import quaternion_matrix

BOX, SPHERE, CYLINDER = 1, 2, 3  # shape_msgs/SolidPrimitive's types
ADD, REMOVE = 0, 1  # krpm_interfaces/CollisionObject's operations
SHAPES = {BOX: ('BOX', 3), SPHERE: ('SPHERE', 1), CYLINDER: ('CYLINDER', 2)}  # name, number of dimensions
REDUNDANCY, SLOW_DOWN = 'redundancy', 'slow_down'  # rrl_node's collision_avoidance
COLLISION_AVOIDANCE = (REDUNDANCY, SLOW_DOWN)
GOLDEN_STEPS = 34  # golden-section steps over a segment: the interval shrinks to 0.618^34 = 8e-8 of it (0.04 um on a
# 0.5 m link: coal agrees to 1e-6 m)
_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)


@compiled
def _dot(x, y):
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


@compiled
def _rotate(R, x):
    """R x for a (3, 3) R (numba's @ needs a BLAS)."""
    return np.array([_dot(R[0], x), _dot(R[1], x), _dot(R[2], x)])


@compiled
def _rotate_back(R, x):
    """R^T x."""
    return np.array([R[0, 0] * x[0] + R[1, 0] * x[1] + R[2, 0] * x[2], R[0, 1] * x[0] + R[1, 1] * x[1] + R[2, 1] * x[2],
                     R[0, 2] * x[0] + R[1, 2] * x[1] + R[2, 2] * x[2]])


@compiled
def segment_closest_points(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> tuple:
    """The closest points of segments p1-q1 and p2-q2 (Ericson 2005, 5.1.9).

    Args:
        p1, q1, p2, q2: (3,) the segments' ends, m.
    Returns:
        (c1 on the first, c2 on the second), (3,) each.

    Example:
        >>> c1, c2 = segment_closest_points(np.zeros(3), np.array([1.0, 0, 0]), np.array([0.5, 1, 0]),
        ...                                 np.array([0.5, 2, 0]))
        >>> c1.tolist(), c2.tolist()
        ([0.5, 0.0, 0.0], [0.5, 1.0, 0.0])
    """
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    s = t = 0.0
    if a <= 1e-18 and e <= 1e-18:
        pass
    elif a <= 1e-18:
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = _dot(d1, r)
        if e <= 1e-18:
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = _dot(d1, d2)
            denominator = a * e - b * b
            s = min(max((b * f - c * e) / denominator, 0.0), 1.0) if denominator > 1e-12 * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t, s = 0.0, min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    return p1 + d1 * s, p2 + d2 * t


@compiled
def signed_distance(x0: float, x1: float, x2: float, shape: int, half: np.ndarray) -> float:
    """The signed distance of the point (x0, x1, x2) from a primitive centred at the origin, m (negative inside).

    Args:
        x0, x1, x2: the point in the primitive's frame, m (scalars: the search over a segment allocates nothing).
        shape: BOX, SPHERE or CYLINDER (axis z).
        half: (3,) a box's half sizes; a sphere's (radius, 0, 0); a cylinder's (half height, radius, 0).

    Example: 1 m above a unit cube's top face, and at its centre (0.5 m deep, the nearest face up):
        >>> [float(signed_distance(0.0, 0.0, z, BOX, np.full(3, 0.5))) for z in (1.5, 0.0)]
        [1.0, -0.5]
    """
    if shape == SPHERE:
        return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2) - half[0]
    if shape == BOX:
        e0, e1, e2 = abs(x0) - half[0], abs(x1) - half[1], abs(x2) - half[2]
        outside = math.sqrt(max(e0, 0.0) ** 2 + max(e1, 0.0) ** 2 + max(e2, 0.0) ** 2)
        return outside + min(max(e0, max(e1, e2)), 0.0)
    radial, axial = math.sqrt(x0 * x0 + x1 * x1) - half[1], abs(x2) - half[0]  # CYLINDER
    return math.sqrt(max(radial, 0.0) ** 2 + max(axial, 0.0) ** 2) + min(max(radial, axial), 0.0)


@compiled
def distance_gradient(x: np.ndarray, shape: int, half: np.ndarray) -> np.ndarray:
    """The outward unit gradient of signed_distance at x: the direction in which it grows fastest.

    Args:
        x: (3,) the point in the primitive's frame, m.
        shape, half: as signed_distance's.
    Returns:
        (3,).
    """
    g = np.zeros(3)
    if shape == SPHERE:
        norm = math.sqrt(_dot(x, x))
        if norm > 0.0:
            g[:] = x / norm
        else:
            g[2] = 1.0
        return g
    if shape == BOX:
        excess = np.abs(x) - half
        outside = math.sqrt(max(excess[0], 0.0) ** 2 + max(excess[1], 0.0) ** 2 + max(excess[2], 0.0) ** 2)
        if outside > 0.0:
            for i in range(3):
                g[i] = math.copysign(max(excess[i], 0.0) / outside, x[i])
            return g
        k = np.argmax(excess)
        g[k] = math.copysign(1.0, x[k])
        return g
    rho = math.sqrt(x[0] * x[0] + x[1] * x[1])  # CYLINDER
    u0, u1 = (x[0] / rho, x[1] / rho) if rho > 0.0 else (1.0, 0.0)
    radial, axial = rho - half[1], abs(x[2]) - half[0]
    outside = math.sqrt(max(radial, 0.0) ** 2 + max(axial, 0.0) ** 2)
    if outside > 0.0:
        g[0], g[1] = u0 * max(radial, 0.0) / outside, u1 * max(radial, 0.0) / outside
        g[2] = math.copysign(max(axial, 0.0) / outside, x[2])
    elif radial > axial:
        g[0], g[1] = u0, u1
    else:
        g[2] = math.copysign(1.0, x[2])
    return g


@compiled
def segment_distance(a: np.ndarray, b: np.ndarray, shape: int, half: np.ndarray) -> tuple:
    """The point of segment a-b nearest a primitive centred at the origin, its signed distance and gradient.

    sd along the segment is convex (sd of a convex set is a convex function), so a golden-section search of
    GOLDEN_STEPS finds its minimum to 8e-8 of the segment's length (at an end, the interval closes in on
    it); a sphere's is the closest point to its centre.

    Args:
        a, b: (3,) the segment's ends in the primitive's frame, m.
        shape, half: as signed_distance's.
    Returns:
        (the point (3,), its sd, m, its unit gradient (3,)).
    """
    d0, d1, d2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    dd = d0 * d0 + d1 * d1 + d2 * d2
    if shape == SPHERE or dd <= 1e-24:
        t = 0.0 if dd <= 1e-24 else min(max(-(a[0] * d0 + a[1] * d1 + a[2] * d2) / dd, 0.0), 1.0)
    else:
        lo, hi = 0.0, 1.0
        t1, t2 = hi - _GOLDEN, lo + _GOLDEN
        f1 = signed_distance(a[0] + d0 * t1, a[1] + d1 * t1, a[2] + d2 * t1, shape, half)
        f2 = signed_distance(a[0] + d0 * t2, a[1] + d1 * t2, a[2] + d2 * t2, shape, half)
        for _ in range(GOLDEN_STEPS):
            if f1 <= f2:
                hi, t2, f2 = t2, t1, f1
                t1 = hi - _GOLDEN * (hi - lo)
                f1 = signed_distance(a[0] + d0 * t1, a[1] + d1 * t1, a[2] + d2 * t1, shape, half)
            else:
                lo, t1, f1 = t1, t2, f2
                t2 = lo + _GOLDEN * (hi - lo)
                f2 = signed_distance(a[0] + d0 * t2, a[1] + d1 * t2, a[2] + d2 * t2, shape, half)
        t = 0.5 * (lo + hi)
    p = np.array([a[0] + d0 * t, a[1] + d1 * t, a[2] + d2 * t])
    return p, signed_distance(p[0], p[1], p[2], shape, half), distance_gradient(p, shape, half)


@compiled
def bounding_radius(shape: int, half: np.ndarray) -> float:
    """The radius of the smallest sphere about the primitive's centre that holds it, m."""
    if shape == SPHERE:
        return half[0]
    if shape == BOX:
        return math.sqrt(_dot(half, half))
    return math.sqrt(half[0] * half[0] + half[1] * half[1])


@compiled
def proximity_kernel(rotations, origins, capsule_frames, capsule_a, capsule_b, capsule_radii, self_pairs,
                     obstacle_frames, obstacle_shapes, obstacle_halves, obstacle_rotations, obstacle_centres,
                     cutoff):
    """Every pair's distance and closest points: the self pairs, then each obstacle against each capsule.

    Args:
        rotations, origins: (F, 3, 3), (F, 3) the chain's frames in the base frame (kinematics.chain_frames).
        capsule_frames (C,) int, capsule_a, capsule_b (C, 3), capsule_radii (C,): the capsules (in their frames).
        self_pairs: (P, 2) int, the capsule pairs checked.
        obstacle_frames (O,) int, obstacle_shapes (O,) int, obstacle_halves (O, 3), obstacle_rotations
            (O, 3, 3), obstacle_centres (O, 3): the obstacles, posed in their frames.
        cutoff: m; a pair whose bounding spheres are farther apart is not computed (inf: every pair is).
    Returns:
        (d (K,) m, K = P + O C, for pair k < P the self pair, then obstacle (k - P) // C against capsule
        (k - P) % C; point_a, point_b (K, 3): the closest points, held on the capsule's frame and the other's,
        in the base frame; normal (K, 3): the unit direction from b to a (zero for a pair not computed);
        frame_a, frame_b (K,) int: their frames).
    """
    C, P, O = capsule_frames.shape[0], self_pairs.shape[0], obstacle_frames.shape[0]
    # The capsules in the base frame, and their bounding spheres (midpoint, radius): scalar loops, as numba
    # allocates every array expression
    A, B, M, reach = np.empty((C, 3)), np.empty((C, 3)), np.empty((C, 3)), np.empty(C)
    for i in range(C):
        R, o, a, b = rotations[capsule_frames[i]], origins[capsule_frames[i]], capsule_a[i], capsule_b[i]
        for r in range(3):
            A[i, r] = o[r] + R[r, 0] * a[0] + R[r, 1] * a[1] + R[r, 2] * a[2]
            B[i, r] = o[r] + R[r, 0] * b[0] + R[r, 1] * b[1] + R[r, 2] * b[2]
            M[i, r] = 0.5 * (A[i, r] + B[i, r])
        reach[i] = 0.5 * math.sqrt((B[i, 0] - A[i, 0]) ** 2 + (B[i, 1] - A[i, 1]) ** 2 + (B[i, 2] - A[i, 2]) ** 2) \
            + capsule_radii[i]
    K = P + O * C
    d, point_a, point_b = np.empty(K), np.zeros((K, 3)), np.zeros((K, 3))
    normal, frame_a, frame_b = np.zeros((K, 3)), np.empty(K, np.int64), np.empty(K, np.int64)
    for k in range(P):
        i, j = self_pairs[k, 0], self_pairs[k, 1]
        frame_a[k], frame_b[k] = capsule_frames[i], capsule_frames[j]
        lower = math.sqrt((M[i, 0] - M[j, 0]) ** 2 + (M[i, 1] - M[j, 1]) ** 2 + (M[i, 2] - M[j, 2]) ** 2) \
            - reach[i] - reach[j]
        if lower > cutoff:
            d[k] = lower
            continue
        c1, c2 = segment_closest_points(A[i], B[i], A[j], B[j])
        gap = c1 - c2
        norm = math.sqrt(_dot(gap, gap))
        d[k] = norm - capsule_radii[i] - capsule_radii[j]
        point_a[k], point_b[k] = c1, c2
        if norm > 0.0:
            normal[k] = gap / norm
    for o in range(O):
        f = obstacle_frames[o]
        if f == 0:  # in the base frame, as most are: as it is
            R, c = obstacle_rotations[o], obstacle_centres[o]
        else:
            R, c = np.empty((3, 3)), origins[f] + _rotate(rotations[f], obstacle_centres[o])
            mul3_kernel(rotations[f], obstacle_rotations[o], R)
        radius = bounding_radius(obstacle_shapes[o], obstacle_halves[o])
        for i in range(C):
            k = P + o * C + i
            frame_a[k], frame_b[k] = capsule_frames[i], f
            lower = math.sqrt((M[i, 0] - c[0]) ** 2 + (M[i, 1] - c[1]) ** 2 + (M[i, 2] - c[2]) ** 2) \
                - reach[i] - radius
            if lower > cutoff:
                d[k] = lower
                continue
            p, sd, g = segment_distance(_rotate_back(R, A[i] - c), _rotate_back(R, B[i] - c), obstacle_shapes[o],
                                        obstacle_halves[o])
            d[k] = sd - capsule_radii[i]
            point_a[k] = point_b[k] = c + _rotate(R, p)
            normal[k] = _rotate(R, g)
    return d, point_a, point_b, normal, frame_a, frame_b


@compiled
def distance_rates_kernel(axes, rotations, origins, rows, point_a, point_b, normal, frame_a, frame_b):
    """The rows g of the pairs `rows`: g w is the rate at which the joint rates w change each pair's distance.

    Args:
        axes: (n, 3) the joints' axes in their frames (Arm.axes).
        rotations, origins: the chain's frames (proximity_kernel's).
        rows: (k,) int, the pairs wanted.
        point_a .. frame_b: proximity_kernel's.
    Returns:
        (k, n): g_r = n^T (J_a(p_a) - J_b(p_b)), joint j moving the frames j + 1 and on.
    """
    n = axes.shape[0]
    G = np.zeros((rows.shape[0], n))
    for r in range(rows.shape[0]):
        k = rows[r]
        for j in range(n):
            R, o, m = rotations[j + 1], origins[j + 1], normal[k]
            z0, z1, z2 = _dot(R[0], axes[j]), _dot(R[1], axes[j]), _dot(R[2], axes[j])
            value = 0.0
            for point, frame, sign in ((point_a[k], frame_a[k], 1.0), (point_b[k], frame_b[k], -1.0)):
                if frame >= j + 1:  # n . (z x (p - o))
                    p0, p1, p2 = point[0] - o[0], point[1] - o[1], point[2] - o[2]
                    value += sign * (m[0] * (z1 * p2 - z2 * p1) + m[1] * (z2 * p0 - z0 * p2)
                                     + m[2] * (z0 * p1 - z1 * p0))
            G[r, j] = value
    return G


@compiled
def near_pairs_kernel(joint_origins, axes, tip, q, capsule_frames, capsule_a, capsule_b, capsule_radii, self_pairs,
                      obstacle_frames, obstacle_shapes, obstacle_halves, obstacle_rotations, obstacle_centres,
                      self_threshold, scene_threshold):
    """A tick's check in one call: the chain's frames at q, every pair's distance (proximity_kernel, pairs beyond
    both thresholds by their bounding spheres not computed), the pairs inside their threshold and their
    distance rates (distance_rates_kernel).

    Args:
        joint_origins, axes, tip: the arm's (Arm.origins, Arm.axes, Arm.tip).  q: (n,) rad.
        capsule_frames .. obstacle_centres: proximity_kernel's.
        self_threshold, scene_threshold: m, a self pair's and an obstacle pair's.
    Returns:
        (rotations, origins, proximity_kernel's six arrays, rows (k,) int of the pairs inside their threshold,
        their distances (k,) and thresholds (k,), m, and their rates G (k, n)).
    """
    rotations, origins = chain_frames_kernel(joint_origins, axes, tip, q)
    d, point_a, point_b, normal, frame_a, frame_b = proximity_kernel(
        rotations, origins, capsule_frames, capsule_a, capsule_b, capsule_radii, self_pairs, obstacle_frames,
        obstacle_shapes, obstacle_halves, obstacle_rotations, obstacle_centres, max(self_threshold, scene_threshold))
    P, count = self_pairs.shape[0], 0
    for k in range(d.shape[0]):
        count += d[k] < (self_threshold if k < P else scene_threshold)
    rows, distances, thresholds = np.empty(count, np.int64), np.empty(count), np.empty(count)
    r = 0
    for k in range(d.shape[0]):
        threshold = self_threshold if k < P else scene_threshold
        if d[k] < threshold:
            rows[r], distances[r], thresholds[r] = k, d[k], threshold
            r += 1
    rates = distance_rates_kernel(axes, rotations, origins, rows, point_a, point_b, normal, frame_a, frame_b)
    return rotations, origins, d, point_a, point_b, normal, frame_a, frame_b, rows, distances, thresholds, rates


@dataclass(frozen=True)
class Obstacle:
    """One primitive of a scene object, posed in a frame of the chain.

    id: the CollisionObject's id.  frame: the index in Arm.frames.  shape: BOX, SPHERE or CYLINDER.
    dimensions: SolidPrimitive's (box x, y, z sizes; sphere radius; cylinder height, radius), m.
    rotation (3, 3), centre (3,): its pose in the frame.
    """

    id: str
    frame: int
    shape: int
    dimensions: tuple
    rotation: np.ndarray
    centre: np.ndarray

    @property
    def half(self) -> np.ndarray:
        """(3,) the half sizes signed_distance takes."""
        dims = self.dimensions
        if self.shape == BOX:
            return 0.5 * np.asarray(dims, dtype=float)
        if self.shape == SPHERE:
            return np.array([dims[0], 0.0, 0.0])
        return np.array([0.5 * dims[0], dims[1], 0.0])


def obstacles_from(arm: Arm, object_id: str, frame_id: str, primitives: Sequence[tuple],
                   poses: Sequence[tuple]) -> tuple[tuple | None, str | None]:
    """The obstacles of a CollisionObject's primitives, checked.

    Args:
        arm: the arm (its frames).
        object_id: the object's id.
        frame_id: the frame its poses are in, one of Arm.frames ('' is the base).
        primitives: (type, dimensions) of each SolidPrimitive.
        poses: (position (3,), quaternion x, y, z, w) of each, in that frame.
    Returns:
        (the Obstacles, None), or (None, why the object is refused).

    Example:
        >>> from krpm_ros.core.arm_file import find_arm_file, load_arm
        >>> arm = load_arm(find_arm_file())
        >>> obstacles_from(arm, 'box', 'world', [(BOX, (1, 1, 1))], [((0, 0, 0), (0, 0, 0, 1))])[1].split(';')[0]
        "frame 'world' is not a frame of the arm's chain (no tf here)"
    """
    frame, problem = frame_index(arm, frame_id)
    if problem:
        return None, problem
    if len(primitives) != len(poses):
        return None, f'{len(primitives)} primitives but {len(poses)} primitive_poses: give one pose for each'
    if not primitives:
        return None, 'no primitives'
    obstacles = []
    for i, ((shape, dimensions), (position, quaternion)) in enumerate(zip(primitives, poses)):
        if shape not in SHAPES:
            return None, (f'primitives[{i}]: type {shape} is not one of '
                          f"{', '.join(f'{name} ({t})' for t, (name, _) in SHAPES.items())}")
        name, count = SHAPES[shape]
        dims = tuple(float(v) for v in dimensions)
        if len(dims) != count:
            return None, f'primitives[{i}]: a {name} has {count} dimensions, not {len(dims)}'
        if not all(np.isfinite(dims)) or min(dims) <= 0.0:
            return None, f'primitives[{i}]: dimensions must be finite and > 0 m, not {list(dims)}'
        position, quaternion = np.asarray(position, dtype=float), np.asarray(quaternion, dtype=float)
        norm = np.linalg.norm(quaternion)
        if not (np.all(np.isfinite(position)) and np.isfinite(norm)) or abs(norm - 1.0) > 1e-3:
            return None, f'primitive_poses[{i}]: not a finite pose with a unit quaternion'
        obstacles.append(Obstacle(object_id, frame, shape, dims, quaternion_matrix(quaternion / norm), position))
    return tuple(obstacles), None


def self_pairs(arm: Arm) -> np.ndarray:
    """The capsule pairs a self-collision check compares: not of one frame, of adjacent frames (the link
    before or after a joint; the last link and the tip, which it carries), or of a disabled pair.

    Args:
        arm: the arm.
    Returns:
        (P, 2) int, indices in arm.capsules.
    """
    n = arm.n

    def body(frame):  # the tip is carried by the last link
        return min(frame, n)

    disabled = {frozenset(map(body, pair)) for pair in arm.disabled_collisions}
    pairs = []
    for i, ci in enumerate(arm.capsules):
        for j in range(i + 1, len(arm.capsules)):
            a, b = body(ci.frame), body(arm.capsules[j].frame)
            if abs(a - b) > 1 and frozenset((a, b)) not in disabled:
                pairs.append((i, j))
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


class Pair(NamedTuple):
    """What one pair is: 'panda_link2 and panda_link5' or 'panda_link7 and obstacle box'."""

    text: str
    scene: bool  # an obstacle of the scene, not the arm itself


class Proximity(NamedTuple):
    """The distances of one configuration (CollisionModel.proximity)."""

    distances: np.ndarray  # (K,) m
    point_a: np.ndarray
    point_b: np.ndarray
    normal: np.ndarray
    frame_a: np.ndarray
    frame_b: np.ndarray
    rotations: np.ndarray  # the chain's frames at the configuration
    origins: np.ndarray
    obstacles: tuple  # the scene's Obstacles, in the order of its pairs


class SceneArrays(NamedTuple):
    """The scene's obstacles, and their fields as proximity_kernel takes them."""

    obstacles: tuple
    frames: np.ndarray
    shapes: np.ndarray
    halves: np.ndarray
    rotations: np.ndarray
    centres: np.ndarray


class CollisionModel:
    """The arm's capsules, the self pairs to check, and a scene of obstacles, as the kernels take them.

    arm: the arm; its capsules and disabled collisions (none: no self checks).
    """

    def __init__(self, arm: Arm):
        self.arm = arm
        caps = arm.capsules
        self.capsule_frames = np.array([c.frame for c in caps], dtype=np.int64)
        self.capsule_a = np.array([c.a for c in caps], dtype=float).reshape(-1, 3)
        self.capsule_b = np.array([c.b for c in caps], dtype=float).reshape(-1, 3)
        self.capsule_radii = np.array([c.radius for c in caps], dtype=float)
        self.pairs = self_pairs(arm)
        self.scene(())

    def scene(self, obstacles: Sequence[Obstacle]) -> None:
        """Take the obstacles to check (the whole scene, replacing the last; one assignment, so a thread that
        reads scene_arrays meanwhile has the old scene or the new one).

        Args:
            obstacles: the Obstacles.
        """
        ob = tuple(obstacles)
        self.scene_arrays = SceneArrays(
            ob, np.array([o.frame for o in ob], dtype=np.int64), np.array([o.shape for o in ob], dtype=np.int64),
            np.array([o.half for o in ob], dtype=float).reshape(-1, 3),
            np.array([o.rotation for o in ob], dtype=float).reshape(-1, 3, 3),
            np.array([o.centre for o in ob], dtype=float).reshape(-1, 3))

    def checks_nothing(self, scene: 'SceneArrays' = None) -> bool:
        """Whether there is no pair to check: no self pair and no obstacle in `scene` (None: the current one)."""
        scene = self.scene_arrays if scene is None else scene
        return not len(self.pairs) and not len(scene.obstacles)

    def proximity(self, q: np.ndarray, cutoff: float = np.inf, scene: 'SceneArrays' = None) -> Proximity:
        """Every pair's distance at joint angles q.

        Args:
            q: (n,) rad.
            cutoff: m; pairs farther apart than this by their bounding spheres get a lower bound instead.
            scene: the obstacles (scene_arrays read once); None: the current ones.
        Returns:
            The Proximity (its arrays in proximity_kernel's order of pairs).
        """
        scene = self.scene_arrays if scene is None else scene
        rotations, origins = chain_frames(self.arm, q)
        return Proximity(*proximity_kernel(rotations, origins, self.capsule_frames, self.capsule_a, self.capsule_b,
                                           self.capsule_radii, self.pairs, *scene[1:], float(cutoff)),
                         rotations, origins, scene.obstacles)

    def near_pairs(self, q: np.ndarray, self_threshold: float, scene_threshold: float,
                   scene: 'SceneArrays') -> tuple:
        """The pairs inside their thresholds at q (near_pairs_kernel): (Proximity, rows, their distances,
        thresholds and rates G)."""
        arm = self.arm
        rotations, origins, *pairs, rows, distances, thresholds, rates = near_pairs_kernel(
            arm.origins, arm.axes, arm.tip, *as_floats(q), self.capsule_frames, self.capsule_a, self.capsule_b,
            self.capsule_radii, self.pairs, *scene[1:], float(self_threshold), float(scene_threshold))
        return Proximity(*pairs, rotations, origins, scene.obstacles), rows, distances, thresholds, rates

    def distance_rates(self, proximity: Proximity, rows: np.ndarray) -> np.ndarray:
        """The rows g of some pairs (distance_rates_kernel): g w is the rate of their distances at rates w.

        Args:
            proximity: of the configuration.
            rows: (k,) int, the pairs.
        Returns:
            (k, n).
        """
        p = proximity
        return distance_rates_kernel(self.arm.axes, p.rotations, p.origins, np.asarray(rows, dtype=np.int64),
                                     p.point_a, p.point_b, p.normal, p.frame_a, p.frame_b)

    def pair(self, proximity: Proximity, k: int) -> Pair:
        """What pair k of a Proximity is.

        Args:
            proximity: the Proximity (its scene).
            k: the pair's index.
        Returns:
            The Pair.
        """
        frames, P, C = self.arm.frames, len(self.pairs), len(self.capsule_frames)
        if k < P:
            i, j = self.pairs[k]
            return Pair(f'{frames[self.capsule_frames[i]]} and {frames[self.capsule_frames[j]]}', False)
        o, i = divmod(k - P, C)
        return Pair(f"{frames[self.capsule_frames[i]]} and obstacle '{proximity.obstacles[o].id}'", True)


def sampled_collision_matrix(arm: Arm, samples: int = 10000, seed: int = 0, near: float = 0.02,
                             touching: float = 0.01) -> list[tuple[int, int, str]]:
    """The self pairs to disable, as MoveIt's setup assistant samples them: over random joint angles within
    the reach limits, a pair never nearer than `near` can never collide, and one always nearer than
    `touching` always touches (loose capsules of links a short link apart).

    Args:
        arm: the arm, its capsules (its own disabled pairs are ignored: every pair is sampled).
        samples: configurations, uniform within the reach limits (+-pi for an unlimited joint).
        seed: of the random generator.
        near, touching: m.
    Returns:
        [(frame, frame, why)], the pairs of frames (indices in arm.frames) to disable, in the order of the
        capsules.
    """
    model = CollisionModel(replace(arm, disabled_collisions=()))
    rng = np.random.default_rng(seed)
    lower, upper = np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi)
    closest = np.full(len(model.pairs), np.inf)
    farthest = np.full(len(model.pairs), -np.inf)
    for q in rng.uniform(lower, upper, (samples, arm.n)):
        d = model.proximity(q).distances
        closest, farthest = np.minimum(closest, d), np.maximum(farthest, d)
    disabled = []
    for (i, j), low, high in zip(model.pairs, closest, farthest):
        a, b = arm.capsules[i].frame, arm.capsules[j].frame
        if low > near:
            disabled.append((a, b, f'never nearer than {1e3 * low:.0f} mm in {samples} samples'))
        elif high < touching:
            disabled.append((a, b, f'always within {1e3 * high:.0f} mm in {samples} samples'))
    return disabled


def segment_configurations(a: np.ndarray, b: np.ndarray, resolution: float) -> int:
    """How many configurations path_contact checks from joint angles a to b (b included): one every
    `resolution` rad of the largest joint change, at least one."""
    return max(1, int(np.ceil(np.abs(b - a).max(initial=0.0) / resolution)))


def path_contact(model: CollisionModel, positions: np.ndarray, clearance: float,
                 resolution: float = 0.01) -> tuple[int, str, float] | None:
    """The first configuration of a joint path, its rows and between them, where a pair comes nearer than
    `clearance` (and nearer than at the path's start: a pair that starts closer may only open).

    Args:
        model: the arm's collision model, with its scene.
        positions: (k, n) joint angles, rad, the start first (a plan's rows).
        clearance: m.
        resolution: rad; between two rows, a configuration every `resolution` of the largest joint change.
    Returns:
        (the row the contact comes before or at, what the pair is, its distance, m), or None.
    """
    positions = np.asarray(positions, dtype=float)
    start = model.proximity(positions[0], clearance).distances
    for row in range(1, len(positions)):
        a, b = positions[row - 1], positions[row]
        count = segment_configurations(a, b, resolution)
        for j in range(1, count + 1):
            proximity = model.proximity(a + (b - a) * (j / count), clearance)
            closer = (proximity.distances < clearance) & (proximity.distances < start)
            if closer.any():
                k = int(np.flatnonzero(closer)[np.argmin(proximity.distances[closer])])
                return row, model.pair(proximity, k).text, float(proximity.distances[k])
    return None
