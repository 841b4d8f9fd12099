"""Arm data files (YAML under config/) and URDF chains, loaded into an `Arm`.

The paper: "the attributes of the manipulator are described in a data file".
Three kinds of file, one `Arm` behind them (the schema is in config/README.md):

- kind: planar   -- the KRPM: pitch joints, each with a link `length`;
- kind: spatial  -- each joint with a URDF-style `origin` {xyz, rpy} and `axis`,
                    and a fixed `tip` origin for the hand;
- kind: urdf     -- the joints of a URDF file between `base_link` and `tip_link`.

Joints carry `lower`, `upper` (reach limits), `velocity` (rate limit), `acceleration`
(limit of the rate's change) and `default` (start angle), in the file's `angle_unit`
(rad, the default, or deg).  URDF has no acceleration tag: a `kind: urdf` file may list
them (`acceleration`), or rrl_node's `acceleration_limits` parameter sets them.
Every problem raises ArmFileError naming the file, the field and what is wrong.
"""

import dataclasses
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Union

import numpy as np
import yaml

from krpm_ros.core.arm import PLANAR, PLANAR_JOINTS, SPATIAL, Arm, Capsule, planar_arm, transform
from krpm_ros.core.collision import sampled_collision_matrix
from krpm_ros.core.frames import frame_index
from krpm_ros.core.meshes import MeshError, enclosing_capsule, mesh_path, mesh_vertices
from krpm_ros.core.rotations import rpy_matrix
from krpm_ros.core.rrl import SINGULAR_CONDITION
from krpm_ros.core.singularity import condition

DEFAULT_ARM = 'krpm4.yaml'  # the paper's 4-joint arm, in the package's config folder
ANGLE_UNITS = {'rad': 1.0, 'deg': math.pi / 180.0}
# A URDF arm's default start must have cond(J J^T) (the RRL's condition with A = I) below
# this, 1e-4 of the RRL's singular threshold: weights A scale cond(J A^-1 J^T) by at most
# max(A) / min(A), so the first steps stay far from the straight line's SINGULAR stop.
START_CONDITION_BOUND = 1e-4 * SINGULAR_CONDITION
URDF_SAMPLES = 1000  # configurations a URDF arm's capsule pairs are sampled at for the ones that always touch
# The nudges tried, in order, as shares of each joint's half-range (pi for a continuous joint).
START_NUDGES = (0.1, 0.2, 0.3, 0.4, 0.5)


class ArmFileError(ValueError):
    """A data file or URDF that does not describe a usable arm."""


class _Fields:
    """Reads typed fields out of parsed YAML, failing with the file and field named."""

    def __init__(self, source):
        self.source = source

    def fail(self, field, problem):
        raise ArmFileError(f'{self.source}: {field}: {problem}')

    def get(self, mapping, key, field, default=...):
        if not isinstance(mapping, dict):
            self.fail(field, f'must be a mapping (got {type(mapping).__name__})')
        if key not in mapping:
            if default is ...:
                self.fail(f'{field}.{key}' if field else key, 'missing')
            return default
        return mapping[key]

    def number(self, value, field):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(field, f'must be a number (got {value!r})')
        if math.isnan(value):
            self.fail(field, 'must not be NaN')
        return float(value)

    def vector(self, value, field, length):
        if not isinstance(value, (list, tuple)) or len(value) != length:
            self.fail(field, f'must be a list of {length} numbers (got {value!r})')
        return np.array([self.number(v, f'{field}[{i}]') for i, v in enumerate(value)])

    def text(self, value, field):
        if not isinstance(value, str) or not value:
            self.fail(field, f'must be a non-empty string (got {value!r})')
        return value


def _limits(fields, joints, unit):
    """lower, upper, velocity, default, acceleration of each joint, converted to rad."""
    rows = []
    for i, joint in enumerate(joints):
        f = f'joints[{i}]'
        lower = fields.number(fields.get(joint, 'lower', f), f'{f}.lower') * unit
        upper = fields.number(fields.get(joint, 'upper', f), f'{f}.upper') * unit
        if not lower < upper:
            fields.fail(f'{f}.lower', f'must be < upper (got {lower:.6g} >= {upper:.6g} rad)')
        velocity, acceleration = (_positive(fields, fields.get(joint, key, f, math.inf), f'{f}.{key}') * unit
                                  for key in ('velocity', 'acceleration'))
        default = fields.number(fields.get(joint, 'default', f, 0.0), f'{f}.default') * unit
        if not lower <= default <= upper:
            fields.fail(f'{f}.default', f'{default:.6g} rad is outside the limits [{lower:.6g}, {upper:.6g}]')
        rows.append((lower, upper, velocity, default, acceleration))
    return np.array(rows).T


def _positive(fields, value, field):
    number = fields.number(value, field)
    if not number > 0:
        fields.fail(field, f'must be > 0 (got {number})')
    return number


def _origin(fields, value, field):
    xyz = fields.vector(fields.get(value, 'xyz', field, [0, 0, 0]), f'{field}.xyz', 3)
    rpy = fields.vector(fields.get(value, 'rpy', field, [0, 0, 0]), f'{field}.rpy', 3)
    return transform(rpy_matrix(rpy), xyz)


def _unit_axis(fields, value, field):
    axis = fields.vector(value, field, 3)
    norm = np.linalg.norm(axis)
    if not norm > 1e-9:
        fields.fail(field, f'must be a non-zero vector (got {list(axis)})')
    return axis / norm


def arm_from_dict(data: dict, source: str = '<arm data>') -> Arm:
    """An Arm from the parsed contents of an arm data file.

    Args:
        data: the parsed YAML (schema in config/README.md).
        source: the file's name, for the error messages.

    Returns:
        The Arm.

    Raises:
        ArmFileError: naming the source, the field and what is wrong.
    """
    fields = _Fields(source)
    if not isinstance(data, dict):
        fields.fail('(top level)', 'must be a mapping of fields')
    kind = fields.get(data, 'kind', '')
    if kind == 'urdf':
        urdf = Path(fields.text(fields.get(data, 'urdf', ''), 'urdf'))
        path = urdf if urdf.is_absolute() else Path(source).parent / urdf
        try:
            xml = path.read_text()
        except OSError as e:
            fields.fail('urdf', f'cannot read {path}: {e.strerror}')
        defaults = data.get('default')
        unit = _unit(fields, data)
        arm = arm_from_urdf(xml, fields.text(fields.get(data, 'base_link', ''), 'base_link'),
                            fields.text(fields.get(data, 'tip_link', ''), 'tip_link'), source=str(path),
                            directory=path.parent, collision=not _replaces_geometry(data))
        if defaults is not None:
            q = fields.vector(defaults, 'default', arm.n) * unit
            if np.any(q < arm.lower) or np.any(q > arm.upper):
                fields.fail('default', 'outside the joint limits of the URDF')
            arm = dataclasses.replace(arm, default_positions=q)
        accelerations = data.get('acceleration')
        if accelerations is not None:
            if not isinstance(accelerations, list) or len(accelerations) != arm.n:
                fields.fail('acceleration', f'must be a list of {arm.n} numbers (got {accelerations!r})')
            arm = dataclasses.replace(arm, acceleration_limits=np.array(
                [_positive(fields, a, f'acceleration[{i}]') for i, a in enumerate(accelerations)]) * unit)
        return _with_collision(fields, data, arm)
    if kind not in (PLANAR, SPATIAL):
        fields.fail('kind', f"must be 'planar', 'spatial' or 'urdf' (got {kind!r})")
    unit = _unit(fields, data)
    joints = fields.get(data, 'joints', '')
    if not isinstance(joints, list) or not joints:
        fields.fail('joints', 'must be a non-empty list of joints')
    names = [fields.text(fields.get(j, 'name', f'joints[{i}]'), f'joints[{i}].name') for i, j in enumerate(joints)]
    if len(set(names)) != len(names):
        fields.fail('joints', f'joint names must be unique (got {names})')
    lower, upper, velocity, default, acceleration = _limits(fields, joints, unit)
    links = [fields.text(j.get('link', f'link{i + 1}'), f'joints[{i}].link') for i, j in enumerate(joints)]
    common = dict(name=str(data.get('name', Path(source).stem)), acceleration_limits=acceleration,
                  link_names=tuple(links),
                  base_frame=fields.text(data.get('base_frame', 'base_link'), 'base_frame'),
                  tip_frame=fields.text(data.get('tip_frame', 'hand'), 'tip_frame'))
    if kind == PLANAR:
        if len(joints) not in PLANAR_JOINTS:
            fields.fail('joints', f'a planar arm has {PLANAR_JOINTS.start} to {PLANAR_JOINTS.stop - 1} '
                                  f'joints (got {len(joints)})')
        lengths = []
        for i, j in enumerate(joints):
            length = fields.number(fields.get(j, 'length', f'joints[{i}]'), f'joints[{i}].length')
            if not length > 0:
                fields.fail(f'joints[{i}].length', f'must be > 0 m (got {length})')
            lengths.append(length)
        return _with_collision(fields, data, planar_arm(lengths, lower, upper, velocity, default, names, **common))
    for i, j in enumerate(joints):
        if j.get('type', 'revolute') not in ('revolute', 'continuous'):
            fields.fail(f'joints[{i}].type', f"only revolute joints are supported (got {j.get('type')!r})")
    origins = np.array([_origin(fields, fields.get(j, 'origin', f'joints[{i}]'), f'joints[{i}].origin')
                        for i, j in enumerate(joints)])
    axes = np.array([_unit_axis(fields, fields.get(j, 'axis', f'joints[{i}]'), f'joints[{i}].axis')
                     for i, j in enumerate(joints)])
    tip = _origin(fields, fields.get(data, 'tip', '', {}), 'tip')
    return _with_collision(fields, data, Arm(kind=SPATIAL, joint_names=tuple(names), origins=origins, axes=axes,
                                             tip=tip, lower=lower, upper=upper, velocity_limits=velocity,
                                             default_positions=default, **common))


def _frame(fields, arm, name, field):
    index, problem = frame_index(arm, fields.text(name, field))
    if problem:
        fields.fail(field, problem)
    return index


def _link_capsules(arm, radius):
    """A capsule of `radius` along each link, from its joint to the next joint (the last to the hand)."""
    return tuple(Capsule(i + 1, np.zeros(3), end, radius) for i, end in enumerate(arm.link_ends))


def _replaces_geometry(data):
    """Whether the file's `collision` block gives the arm's geometry (capsules or link_radius), not the URDF's."""
    block = data.get('collision')
    return isinstance(block, dict) and bool({'capsules', 'link_radius'} & set(block))


def _with_collision(fields, data, arm):
    """The arm with the collision geometry of the file's `collision` block (config/README.md), if any."""
    block = data.get('collision')
    if block is None:
        return arm
    field = 'collision'
    if not isinstance(block, dict):
        fields.fail(field, 'must be a mapping (capsules, link_radius, disabled)')
    capsules = [] if _replaces_geometry(data) else list(arm.capsules)  # a URDF's, unless replaced
    if 'link_radius' in block:
        capsules.extend(_link_capsules(arm, _positive(fields, block['link_radius'], f'{field}.link_radius')))
    for i, c in enumerate(block.get('capsules', ())):
        f = f'{field}.capsules[{i}]'
        radius = fields.number(fields.get(c, 'radius', f), f'{f}.radius')
        if radius < 0:
            fields.fail(f'{f}.radius', f'must be >= 0 m (got {radius})')
        capsules.append(Capsule(_frame(fields, arm, fields.get(c, 'link', f), f'{f}.link'),
                                fields.vector(fields.get(c, 'a', f), f'{f}.a', 3),
                                fields.vector(fields.get(c, 'b', f), f'{f}.b', 3), radius))
    disabled = []
    for i, pair in enumerate(block.get('disabled', ())):
        f = f'{field}.disabled[{i}]'
        if not isinstance(pair, list) or len(pair) != 2:
            fields.fail(f, f'must be a pair of frame names (got {pair!r})')
        disabled.append(tuple(_frame(fields, arm, name, f) for name in pair))
    return dataclasses.replace(arm, capsules=tuple(capsules), disabled_collisions=tuple(disabled))


def _unit(fields, data):
    unit = data.get('angle_unit', 'rad')
    if unit not in ANGLE_UNITS:
        fields.fail('angle_unit', f"must be 'rad' or 'deg' (got {unit!r})")
    return ANGLE_UNITS[unit]


def load_arm(path: Union[str, Path]) -> Arm:
    """The Arm described by the YAML data file at `path`.

    Args:
        path: the arm file.

    Returns:
        The Arm.

    Raises:
        ArmFileError: unreadable file, bad YAML, or a bad field (named).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ArmFileError(f'{path}: cannot read the arm file: {e.strerror}') from None
    if text.lstrip().startswith('<'):
        raise ArmFileError(f'{path}: a URDF, not an arm file: name it in one (kind: urdf, urdf: {path.name}, '
                           'base_link, tip_link; config/README.md)')
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ArmFileError(f'{path}: not valid YAML: {e}') from None
    return arm_from_dict(data, str(path))


def _floats(fields, text, field):
    try:
        return [float(v) for v in text.split()]
    except ValueError:
        fields.fail(field, f'must be numbers (got {text!r})')


def _urdf_origin(fields, element, field):
    """The transform of a URDF element's <origin> (the identity without one)."""
    origin = element.find('origin')
    if origin is None:
        return np.eye(4)
    return _origin(fields, {'xyz': _floats(fields, origin.get('xyz', '0 0 0'), f'{field} origin xyz'),
                            'rpy': _floats(fields, origin.get('rpy', '0 0 0'), f'{field} origin rpy')},
                   f'{field} origin')


def arm_from_urdf(xml: str, base_link: str, tip_link: str, source: str = 'robot_description',
                  directory: Path = None, collision: bool = True) -> Arm:
    """The revolute chain of a URDF (e.g. a robot_description string) from base_link to tip_link.

    Fixed joints are folded into the origins; revolute joints keep their URDF
    limits, continuous joints get infinite ones.  The planar task is not
    inferred: a URDF arm is spatial.  Default angles: see `non_singular_start`.
    Joints that mimic another (`<mimic>`) are refused: the chain would
    treat them as independent joints.  The collision geometry is the <collision>
    elements of the chain's links, also of links fixed to them along the chain
    (see _urdf_capsules); a mesh that cannot be read is named in unread_geometry.

    Args:
        xml: the URDF text.
        base_link, tip_link: the links at the ends of the chain.
        source: the URDF's name, for the error messages.
        directory: the URDF file's folder, for mesh paths relative to it; None for a string.
        collision: False: read no collision geometry (an arm file that gives its own).

    Returns:
        The Arm (kind SPATIAL).

    Raises:
        ArmFileError: bad XML, missing links, a mimic joint in the chain, or a chain that is not
            a revolute serial chain.
    """
    try:
        robot = ET.fromstring(xml)
    except ET.ParseError as e:
        raise ArmFileError(f'{source}: not valid URDF XML: {e}') from None
    fields = _Fields(source)
    by_child = {}
    for joint in robot.iter('joint'):
        child = joint.find('child')
        if child is not None:
            by_child[child.get('link')] = joint
    links = {link.get('name') for link in robot.iter('link')}
    for field, link in (('base_link', base_link), ('tip_link', tip_link)):
        if link not in links:
            fields.fail(field, f"link '{link}' not found in the URDF (links: {', '.join(sorted(links))})")
    chain, link = [], tip_link
    while link != base_link:
        if link not in by_child:
            fields.fail('tip_link', f"'{tip_link}' is not below '{base_link}' in the URDF tree")
        chain.append(by_child[link])
        link = by_child[link].find('parent').get('link')
    chain.reverse()

    names, links, origins, axes, limits, pending = [], [], [], [], [], np.eye(4)
    placed = [(base_link, 0, np.eye(4))]  # (link, frame, the link's pose in that frame) of every link on the chain
    for joint in chain:
        name, kind = joint.get('name'), joint.get('type')
        f = f"joint '{name}'"
        T = pending @ _urdf_origin(fields, joint, f)
        if kind == 'fixed':
            pending = T
            placed.append((joint.find('child').get('link'), len(names), pending))
            continue
        if kind not in ('revolute', 'continuous'):
            fields.fail(f, f"joint type '{kind}' is not supported (revolute, continuous and fixed are)")
        mimic = joint.find('mimic')
        if mimic is not None:
            fields.fail(f, f"mimics joint '{mimic.get('joint')}' (<mimic>): mimic joints are not supported "
                           f"(it would move independently); make it fixed or leave it out of the chain")
        axis_el = joint.find('axis')
        axis = [1.0, 0.0, 0.0] if axis_el is None else _floats(fields, axis_el.get('xyz', ''), f'{f} axis')
        limit = joint.find('limit')
        if kind == 'continuous':
            lower, upper = -math.inf, math.inf
        elif limit is None or limit.get('lower') is None or limit.get('upper') is None:
            fields.fail(f, 'a revolute joint needs <limit lower= upper=>')
        else:
            lower, upper = (_floats(fields, limit.get(k), f'{f} limit {k}')[0] for k in ('lower', 'upper'))
            if not lower < upper:
                fields.fail(f'{f} limit', f'lower must be < upper (got {lower} >= {upper})')
        velocity = math.inf if limit is None else _floats(fields, limit.get('velocity', 'inf'), f'{f} velocity')[0]
        names.append(name)
        links.append(joint.find('child').get('link'))
        origins.append(T)
        axes.append(_unit_axis(fields, axis, f'{f} axis'))
        limits.append((lower, upper, velocity if velocity > 0 else math.inf))
        pending = np.eye(4)
        placed.append((links[-1], len(names), pending))
    if not names:
        fields.fail('tip_link', f"no revolute joint between '{base_link}' and '{tip_link}'")
    lower, upper, velocity = np.array(limits).T
    if tip_link != links[-1]:  # fixed joints lead to the tip: its link's geometry rides the hand frame
        placed[-1] = (tip_link, len(names) + 1, np.eye(4))
    link_elements = {link.get('name'): link for link in robot.iter('link')}
    capsules, unread = [], []
    for link, frame, pose in placed if collision else ():
        capsules.extend(_urdf_capsules(fields, link_elements[link], frame, pose, directory, unread))
    arm = Arm(name=robot.get('name', 'urdf'), kind=SPATIAL, joint_names=tuple(names),
              origins=np.array(origins), axes=np.array(axes), tip=pending, lower=lower, upper=upper,
              velocity_limits=velocity, default_positions=np.zeros(len(names)), base_frame=base_link,
              tip_frame=tip_link, link_names=tuple(links), capsules=tuple(capsules), unread_geometry=tuple(unread))
    # A URDF has no collision matrix (MoveIt keeps it in the SRDF): the pairs that touch everywhere are disabled
    touching = [(a, b) for a, b, _ in sampled_collision_matrix(arm, URDF_SAMPLES, near=np.inf)] if capsules else []
    return dataclasses.replace(arm, default_positions=non_singular_start(arm), disabled_collisions=tuple(touching))


def _urdf_capsules(fields, link, frame, pose, directory, unread):
    """The capsules of a URDF link's <collision> elements, each holding its shape: a sphere as it is; a cylinder as
    the capsule of its axis and radius; a box as the capsule along its longest side; a mesh as its enclosing
    capsule (core/meshes.py, so also its convex hull).

    Args:
        fields: the URDF's _Fields (error messages).
        link: the <link> element.
        frame: the index of the chain frame the link is fixed in.
        pose: (4, 4) the link's pose in that frame.
        directory: the URDF's folder (relative mesh paths), or None.
        unread: a list that gets why a mesh gave no capsule.

    Yields:
        Capsules in that frame.
    """
    for element in link.iter('collision'):
        geometry = element.find('geometry')
        f = f"link '{link.get('name')}' collision"
        T = pose @ _urdf_origin(fields, element, f)
        centre = T[:3, 3]
        shape = None if geometry is None else next(iter(geometry), None)
        if shape is None:
            continue
        if shape.tag == 'sphere':
            radius = _floats(fields, shape.get('radius', ''), f'{f} sphere radius')[0]
            yield Capsule(frame, centre, centre, radius)
        elif shape.tag == 'cylinder':
            radius, length = (_floats(fields, shape.get(k, ''), f'{f} cylinder {k}')[0] for k in ('radius', 'length'))
            half = 0.5 * length * T[:3, 2]
            yield Capsule(frame, centre - half, centre + half, radius)
        elif shape.tag == 'box':
            size = np.array(_floats(fields, shape.get('size', ''), f'{f} box size'))
            longest = int(np.argmax(size))
            half = 0.5 * size[longest] * T[:3, longest]
            yield Capsule(frame, centre - half, centre + half, 0.5 * np.linalg.norm(np.delete(size, longest)))
        elif shape.tag == 'mesh':
            scale = _floats(fields, shape.get('scale', '1 1 1'), f'{f} mesh scale')
            if len(scale) != 3:
                fields.fail(f'{f} mesh scale', f'must be 3 numbers (got {shape.get("scale")!r})')
            try:
                vertices = mesh_vertices(mesh_path(shape.get('filename', ''), directory), scale)
            except MeshError as e:
                unread.append(f"{fields.source}: link '{link.get('name')}' has no collision geometry from {e}")
                continue
            fit = enclosing_capsule(vertices @ T[:3, :3].T + centre)
            yield Capsule(frame, fit.a, fit.b, fit.radius)
        else:  # e.g. <capsule>, which some tools write and URDF does not define
            unread.append(f"{fields.source}: link '{link.get('name')}' has no collision geometry from <{shape.tag}>: "
                          'not a URDF shape (box, cylinder, sphere, mesh)')


def non_singular_start(arm: Arm) -> np.ndarray:
    """A deterministic default start of a URDF arm: the mid-range, nudged off a singular configuration.

    The mid-range (0 for a continuous joint) is q = 0 for UR5-, iiwa- and Gen3-like arms, where
    J is singular and the paper's straight line (eq. 13) stops SINGULAR at step 1.  The mid-range
    is kept when cond(J J^T) (krpm_ros.core.singularity.condition with A = I) is below
    START_CONDITION_BOUND, 1e-4 of the RRL's singular threshold; otherwise the first below it of
    q_i = mid_i + s (-1)^i f h_i, for f in START_NUDGES and s = +1, -1, with h_i the half-range
    (pi when continuous); if none is, the best of them.

    Args:
        arm: the arm (its limits; its default positions are not used).

    Returns:
        (n,) joint angles inside the limits, rad.
    """
    lower, upper = arm.search_limits()
    mid, half = (lower + upper) / 2.0, (upper - lower) / 2.0
    alternating = (-1.0) ** np.arange(arm.n)
    candidates = [mid] + [mid + sign * share * alternating * half
                          for share in START_NUDGES for sign in (1.0, -1.0)]
    conditions = []
    for q in candidates:
        conditions.append(condition(arm, q, np.ones(arm.n)))
        if conditions[-1] < START_CONDITION_BOUND:
            return q
    return candidates[int(np.argmin(conditions))]


def package_config(name: str) -> Path:
    """A file of the installed share/krpm_ros/config, or of the source tree when not installed.

    Args:
        name: the file's name in config/.

    Returns:
        Its path (which may not exist).
    """
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory('krpm_ros')) / 'config' / name
        except PackageNotFoundError:
            pass
    except ImportError:
        pass
    return Path(__file__).resolve().parents[2] / 'config' / name


def find_arm_file(name: str = '') -> Path:
    """The path of the arm file `name`.

    Args:
        name: a path, used as given when it exists; else a file of the package's config
            folder (a bare file name such as 'panda.yaml'); empty: DEFAULT_ARM.

    Returns:
        The path.
    """
    path = Path(name or DEFAULT_ARM)
    if not path.is_absolute() and not path.exists():
        path = package_config(str(path))
    return path
