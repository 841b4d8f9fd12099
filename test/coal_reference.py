"""The same collision geometry in coal (the distance library under pinocchio), the independent judge of
core/collision.py's distances (test/core/test_collision.py, bench/core_bench.py)."""

import coal
import numpy as np

from krpm_ros.core.collision import BOX, CYLINDER, SPHERE


def capsule(a, b, radius):
    """The coal geometry and its placement of the capsule of segment a-b (base frame), a sphere when a == b."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length < 1e-12:
        return coal.Sphere(radius), coal.Transform3s(np.eye(3), a)
    z = axis / length
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return coal.Capsule(radius, length), coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), 0.5 * (a + b))


def primitive(obstacle):
    """The coal geometry and its placement of a core.collision.Obstacle fixed in the base frame."""
    d = obstacle.dimensions
    if obstacle.shape == BOX:
        geometry = coal.Box(*d)
    elif obstacle.shape == SPHERE:
        geometry = coal.Sphere(d[0])
    else:
        assert obstacle.shape == CYLINDER
        geometry = coal.Cylinder(d[1], d[0])
    return geometry, coal.Transform3s(obstacle.rotation, obstacle.centre)


def world_capsules(arm, rotations, origins):
    """(a, b, radius) of each of the arm's capsules in the base frame, at the chain frames given."""
    return [(origins[c.frame] + rotations[c.frame] @ c.a, origins[c.frame] + rotations[c.frame] @ c.b, c.radius)
            for c in arm.capsules]


def model_pairs(model, obstacles, ends):
    """The coal geometry pairs in the order of a Proximity's pairs: the self pairs, then each obstacle against
    each capsule."""
    pairs = [(capsule(*ends[i]), capsule(*ends[j])) for i, j in model.pairs]
    return pairs + [(primitive(o), capsule(*end)) for o in obstacles for end in ends]


def distance(first, second, request=None, result=None):
    """coal's distance of two placed geometries, m; its GJK to 1e-10 (its default 1e-6 leaves cylinder
    distances 3e-6 m off)."""
    if request is None:
        request = coal.DistanceRequest()
        request.gjk_tolerance = 1e-10
    return coal.distance(*first, *second, request, result or coal.DistanceResult())
