"""A URDF's collision meshes: where a <mesh filename> is, its vertices, and the capsule that encloses it.

The collision model is capsules (core/collision.py), so a mesh enters it as one capsule that holds every vertex,
hence the mesh's convex hull (a capsule is convex).  The fit: the segment lies on the vertices' principal axis
(largest PCA axis, through their centroid); for each trial radius (STEP apart, from the vertices' largest
distance to that axis) the segment is the shortest one on the axis that holds every vertex, and the radius of
the smallest capsule volume is kept.  End points and radius are on a STEP grid (the numbers an arm file shows),
checked again after rounding.  The capsule is a conservative stand-in: its distances are at most the fit's
looseness below the hull's (the volume ratio is printed by scripts/fit_capsules.py for the shipped arms).

Meshes are read with trimesh (.stl, .obj, .ply, .off, .glb; .dae through pycollada), imported only when a URDF
names a mesh.
"""

import math
import os
from pathlib import Path
from typing import NamedTuple, Optional, Sequence
from urllib.parse import unquote, urlparse

import numpy as np

STEP = 1e-3                 # rounding grid of radii and end points, m
ENCLOSURE_TOLERANCE = 1e-6  # an accepted capsule clears every vertex by this much (m), so printing it cannot break it
ROUNDING_SHRINKS = [0.0, 0.25e-3, 0.5e-3, 0.75e-3, math.sqrt(3) * STEP / 2]   # the last one always suffices


class MeshError(ValueError):
    """A mesh that cannot be found or read."""


class CapsuleFit(NamedTuple):
    """An enclosing capsule: the segment a-b (m), its radius (m), the largest vertex excess (m, <= 0: every
    vertex inside) and its volume (m^3)."""

    a: np.ndarray
    b: np.ndarray
    radius: float
    excess: float
    volume: float


def mesh_path(filename: str, directory: Optional[Path] = None) -> Path:
    """The file a URDF <mesh filename> names.

    package://pkg/rest is rest under pkg's share directory, found in the ament index (AMENT_PREFIX_PATH, as
    robot_state_publisher and rviz find it); file:///abs is the absolute path; a plain path is taken relative
    to the URDF's directory.

    Args:
        filename: the attribute's text.
        directory: the URDF file's directory; None for a URDF from a string (robot_description).

    Returns:
        The path, which exists.

    Raises:
        MeshError: saying what was looked for, and where.

    Example:
        >>> mesh_path('file:///etc/hostname')
        PosixPath('/etc/hostname')
    """
    url = urlparse(filename)
    if url.scheme == 'package':
        try:
            from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        except ImportError:
            raise MeshError(f'{filename}: package:// needs ament_index_python (a ROS 2 environment)') from None
        try:
            path = Path(get_package_share_directory(url.netloc)) / unquote(url.path).lstrip('/')
        except PackageNotFoundError:
            prefixes = os.environ.get('AMENT_PREFIX_PATH', '') or '(empty)'
            raise MeshError(f"{filename}: package '{url.netloc}' is not installed (AMENT_PREFIX_PATH: "
                            f'{prefixes}); source its workspace') from None
        except ValueError as e:  # not a package name
            raise MeshError(f'{filename}: {e}') from None
    elif url.scheme == 'file':
        path = Path(unquote(url.path))
    elif url.scheme == '':
        path = Path(filename)
        if not path.is_absolute():
            if directory is None:
                raise MeshError(f'{filename}: a relative path in a URDF string; use package:// or file://')
            path = directory / path
    else:
        raise MeshError(f'{filename}: {url.scheme}:// is not supported (package://, file:// and paths are)')
    if not path.is_file():
        raise MeshError(f'{filename}: no such file {path}')
    return path


def mesh_vertices(path: Path, scale: Sequence[float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    """The vertices of a mesh file, scaled as a URDF <mesh scale> scales them.

    Args:
        path: the mesh file.
        scale: the factors along x, y, z.

    Returns:
        (k, 3) vertices in the mesh's frame, m.

    Raises:
        MeshError: the file is not a mesh trimesh can read, or has no vertices.
    """
    import trimesh  # only a URDF with meshes needs it
    try:
        # A scene (.dae, .glb) is flattened into one mesh with its nodes' transforms applied
        vertices = np.asarray(trimesh.load(str(path), force='mesh').vertices, dtype=float)
    except Exception as e:  # the parsers of many formats raise many kinds of errors on a bad file
        raise MeshError(f'{path}: cannot read the mesh: {e}') from None
    if vertices.ndim != 2 or len(vertices) == 0:
        raise MeshError(f'{path}: the mesh has no vertices')
    return vertices * np.asarray(scale, dtype=float)


def capsule_volume(a: np.ndarray, b: np.ndarray, radius: float) -> float:
    """Volume of a capsule: pi r^2 |b - a| + 4/3 pi r^3.

    Args:
        a, b: segment end points, m.
        radius: m.

    Returns:
        m^3.

    Example:
        >>> round(capsule_volume(np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.5), 4)  # pi/4 + pi/6
        1.309
    """
    return math.pi * radius ** 2 * float(np.linalg.norm(np.subtract(b, a))) + 4 / 3 * math.pi * radius ** 3


def largest_excess(vertices: np.ndarray, a: np.ndarray, b: np.ndarray, radius: float) -> float:
    """How far the vertex farthest outside a capsule lies outside it.

    Args:
        vertices: (k, 3) points.
        a, b: segment end points.
        radius: radius.

    Returns:
        max over vertices of distance(vertex, segment ab) - radius (<= 0: the capsule holds them all).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    segment = b - a
    length_squared = float(segment @ segment)
    share = np.clip((vertices - a) @ segment / length_squared, 0, 1) if length_squared > 0 else np.zeros(len(vertices))
    closest = a + share[:, None] * segment
    return float(np.max(np.linalg.norm(vertices - closest, axis=1)) - radius)


def principal_axis(vertices: np.ndarray) -> tuple:
    """The vertices' centroid and largest principal direction.

    Args:
        vertices: (k, 3) points.

    Returns:
        (centroid, unit direction), the direction's largest component positive (a repeatable sign).
    """
    centroid = vertices.mean(axis=0)
    _, _, right = np.linalg.svd(vertices - centroid, full_matrices=False)
    direction = right[0]
    return centroid, direction if direction[np.argmax(np.abs(direction))] > 0 else -direction


def shortest_segment(along: np.ndarray, off_axis: np.ndarray, radius: float) -> tuple:
    """The shortest segment on the axis whose capsule of the given radius holds every vertex.

    A vertex at axial coordinate t and distance d from the axis lies inside if the segment reaches
    t - sqrt(r^2 - d^2) (its far end) and t + sqrt(r^2 - d^2) (its near end); when the two bounds cross, one point
    (a sphere) between them does.

    Args:
        along: (k,) vertices' coordinates along the axis.
        off_axis: (k,) vertices' distances from the axis (all <= radius).
        radius: the trial radius.

    Returns:
        (t_start, t_end) with t_start <= t_end.
    """
    reach = np.sqrt(np.maximum(radius ** 2 - off_axis ** 2, 0.0))
    t_start, t_end = float(np.min(along + reach)), float(np.max(along - reach))
    if t_start > t_end:
        t_start = t_end = (t_start + t_end) / 2
    return t_start, t_end


def rounded_capsule(vertices: np.ndarray, centroid: np.ndarray, direction: np.ndarray, radius: float):
    """The capsule of a radius on the grid, its end points rounded to the grid, that holds the vertices.

    The segment is fitted for a slightly smaller radius when rounding the end points would push a vertex out; at a
    shrink of half the grid's diagonal no vertex can be pushed out (an end point moves by at most that much).

    Args:
        vertices: (k, 3) points.
        centroid, direction: the axis.
        radius: trial radius, a multiple of STEP.

    Returns:
        (a, b, excess), or None when no shrink keeps both the radius feasible and the vertices inside.
    """
    relative = vertices - centroid
    along = relative @ direction
    off_axis = np.linalg.norm(relative - np.outer(along, direction), axis=1)
    for shrink in ROUNDING_SHRINKS:
        if radius - shrink < off_axis.max():
            return None
        t_start, t_end = shortest_segment(along, off_axis, radius - shrink)
        a = np.round((centroid + t_start * direction) / STEP) * STEP
        b = np.round((centroid + t_end * direction) / STEP) * STEP
        excess = largest_excess(vertices, a, b, radius)
        if excess <= -ENCLOSURE_TOLERANCE:
            return a, b, excess
    return None


def enclosing_capsule(vertices: np.ndarray) -> CapsuleFit:
    """The enclosing capsule of smallest volume on the vertices' principal axis, on the STEP grid.

    Args:
        vertices: (k, 3) points, e.g. a link's mesh in the link frame.

    Returns:
        The CapsuleFit.

    Example:
        >>> box = np.array([[x, y, z] for x in (-0.05, 0.05) for y in (-0.05, 0.05) for z in (0.0, 0.4)])
        >>> fit = enclosing_capsule(box)  # along z; the radius holds the edges, 70.7 mm off the axis
        >>> (fit.a.round(3) + 0.0).tolist(), (fit.b.round(3) + 0.0).tolist(), fit.radius, fit.excess <= 0
        ([0.0, 0.0, 0.006], [0.0, 0.0, 0.394], 0.071, True)
    """
    centroid, direction = principal_axis(vertices)
    relative = vertices - centroid
    along = relative @ direction
    smallest = float(np.max(np.linalg.norm(relative - np.outer(along, direction), axis=1)))
    largest = float(np.max(np.linalg.norm(relative, axis=1))) + 2 * STEP   # at this radius a sphere does
    best = None
    for steps in range(math.ceil(smallest / STEP), math.ceil(largest / STEP) + 1):
        radius = round(steps * STEP, 6)
        fit = rounded_capsule(vertices, centroid, direction, radius)
        if fit is not None and (best is None or capsule_volume(fit[0], fit[1], radius) < best.volume):
            best = CapsuleFit(fit[0], fit[1], radius, fit[2], capsule_volume(fit[0], fit[1], radius))
    return best
