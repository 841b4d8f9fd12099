"""Fit one enclosing capsule per link to the Panda's, UR5's and xArm7's collision meshes; write them as our arms'
geometry.

For each link of an arm's chain that has a collision mesh (Panda: panda_link0 .. panda_link7; UR5: base_link,
shoulder_link, upper_arm_link, forearm_link, wrist_1_link, wrist_2_link, wrist_3_link; xArm7: link_base, link1 ..
link7) it reads the collision mesh that the makers' URDF names (franka_description, ur_description and
xarm_description as example-robot-data 6.0.0 ships them) with krpm_ros.core.meshes.mesh_vertices, places the
vertices in the link frame by the URDF's <collision><origin> and then in OUR arm file's link frame
(config/panda.yaml, config/ur5.urdf, config/xarm7.urdf: the script compares the files' link frames with the makers'
and applies any difference), and fits the capsule that krpm_ros fits to a URDF's mesh at run time
(krpm_ros.core.meshes.enclosing_capsule: on the principal axis, 1 mm grid, every vertex inside).

It prints the fit table (radius, length, largest vertex excess, capsule volume / convex hull volume, the hull by coal's
qhull), the YAML block for config/panda.yaml and the <collision> elements for the URDFs.  With --write it writes them
into those files (replacing what an earlier run wrote, and the URDFs' <mesh> collisions, whose meshes are not
shipped; a link whose best capsule is a sphere gets a <sphere>), then reloads the files and checks again that every
capsule encloses its mesh.

Needs example-robot-data and coal (pip install -r requirements/bench.txt).  Run:

    python scripts/fit_capsules.py [--write]
"""
import argparse
import math
import re
import sys
import sysconfig
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from krpm_ros.core.arm import transform
from krpm_ros.core.arm_file import arm_from_urdf, load_arm
from krpm_ros.core.kinematics import chain_frames
from krpm_ros.core.meshes import enclosing_capsule, largest_excess, mesh_vertices
from krpm_ros.core.rotations import rpy_matrix

ROOT = Path(__file__).resolve().parent.parent
PANDA_YAML = ROOT / 'config' / 'panda.yaml'
ROBOTS = Path(sysconfig.get_paths()['purelib']) / 'cmeel.prefix' / 'share' / 'example-robot-data' / 'robots'
PANDA_MAKER_URDF = ROBOTS / 'panda_description' / 'urdf' / 'panda.urdf'
PACKAGE_PREFIX = 'package://example-robot-data/robots/'
PANDA_CHAIN = ('panda_link0', 'panda_link8')   # base and tip links of both Panda files (panda.yaml: base/tip_frame)
# The URDF arms: (name, our file, the makers' URDF it was copied from, base and tip links)
URDF_ARMS = [('ur5', ROOT / 'config' / 'ur5.urdf', ROBOTS / 'ur_description' / 'urdf' / 'ur5_joint_limited_robot.urdf',
              ('base_link', 'tool0')),
             ('xarm7', ROOT / 'config' / 'xarm7.urdf', ROBOTS / 'xarm_description' / 'urdf' / 'xarm7.urdf',
              ('link_base', 'link7'))]
FRAME_TOLERANCE = 1e-9
YAML_HEADER = '# Collision geometry:'
URDF_COMMENT = ('<!-- cylinders of length |b - a|: krpm_ros reads each as the capsule around that segment '
                '(scripts/fit_capsules.py fitted them to ur_description\'s collision meshes) -->')


# ---------------------------------------------------------------------------------------------- frames

def rpy_of_z_axis(direction):
    """URDF rpy of a frame whose z axis is the given direction (roll 0).

    Args:
        direction: unit 3-vector.
    Returns:
        (roll, pitch, yaw) in rad with rpy_matrix(...) @ [0, 0, 1] == direction.
    """
    pitch = math.acos(max(-1.0, min(1.0, direction[2])))
    yaw = math.atan2(direction[1], direction[0]) if math.hypot(direction[0], direction[1]) > 1e-12 else 0.0
    return 0.0, pitch, yaw


def frame_offsets(our_arm, maker_arm):
    """The fixed transform from the makers' link frame to ours, per frame, and how the two files differ.

    Both chains (krpm_ros.core.kinematics.chain_frames) are compared at q = 0: the offset of a frame is
    inv(our pose) @ maker pose; the joint axes (in the base frame) must agree too, or the two chains move differently
    and no fixed offset maps one on the other.

    Args:
        our_arm, maker_arm: the Arms of our file and of the makers' URDF, with the same frames.
    Returns:
        ({frame: 4x4 offset, maker link frame -> our link frame}, [differences found, as text]).
    """
    if our_arm.frames != maker_arm.frames:
        raise SystemExit(f'frames differ: ours {our_arm.frames}, the makers\' {maker_arm.frames}')
    (ours, our_origins), (makers, maker_origins) = (chain_frames(arm, np.zeros(arm.n)) for arm in (our_arm, maker_arm))
    offsets, differences = {}, []
    for i, link in enumerate(our_arm.frames):
        offset = np.linalg.inv(transform(ours[i], our_origins[i])) @ transform(makers[i], maker_origins[i])
        offsets[link] = offset
        if not np.allclose(offset, np.eye(4), atol=FRAME_TOLERANCE):
            differences.append(f'{link}: our frame = maker frame moved by {np.round(offset[:3, 3], 6).tolist()} m, '
                               f'rotated by {np.round(offset[:3, :3], 6).tolist()} (vertices transformed into ours)')
        if 0 < i <= our_arm.n:
            our_axis, maker_axis = ours[i] @ our_arm.axes[i - 1], makers[i] @ maker_arm.axes[i - 1]
            if not np.allclose(our_axis, maker_axis, atol=FRAME_TOLERANCE):
                differences.append(f'{link}: joint axis {our_axis.round(6).tolist()} != '
                                   f'maker {maker_axis.round(6).tolist()}')
    return offsets, differences


# ---------------------------------------------------------------------------------------------- meshes

def has_collision_mesh(maker_urdf, link):
    """Whether the makers' URDF gives the link a <collision> with a <mesh>."""
    element = ET.parse(maker_urdf).getroot().find(f"link[@name='{link}']")
    return element is not None and element.find('collision/geometry/mesh') is not None


def collision_vertices(maker_urdf, link):
    """The vertices of a link's collision mesh(es) in the makers' link frame.

    Args:
        maker_urdf: the makers' URDF, whose <collision><geometry><mesh> name files under example-robot-data.
        link: the link's name.
    Returns:
        (n, 3) array in m, every <collision> of the link with a mesh, each moved by its <origin> and scaled by its
        mesh's scale.
    """
    element = ET.parse(maker_urdf).getroot().find(f"link[@name='{link}']")
    parts = []
    for collision in element.findall('collision'):
        mesh = collision.find('geometry/mesh')
        if mesh is None:
            continue
        path = ROBOTS / mesh.get('filename').removeprefix(PACKAGE_PREFIX)
        scale = np.array([float(v) for v in mesh.get('scale', '1 1 1').split()])
        vertices = mesh_vertices(path, scale)
        origin = collision.find('origin')
        xyz, rpy = ([float(v) for v in (origin.get(key, '0 0 0') if origin is not None else '0 0 0').split()]
                    for key in ('xyz', 'rpy'))
        parts.append(apply(transform(rpy_matrix(rpy), xyz), vertices))
    if not parts:
        raise SystemExit(f'{maker_urdf}: link {link} has no collision mesh')
    return np.vstack(parts)


def convex_hull_volume(vertices):
    """Volume of the vertices' convex hull (coal's qhull).

    Args:
        vertices: (n, 3) array.
    Returns:
        volume in m^3.
    """
    import coal
    points = coal.StdVec_Vec3s()
    points.extend(list(vertices))
    return coal.Convex.convexHull(points, True, 'Qt').computeVolume()


def apply(pose, vertices):
    """Points moved by a rigid transform.

    Args:
        pose: 4x4 matrix.
        vertices: (n, 3) array.
    Returns:
        (n, 3) array.
    """
    return vertices @ pose[:3, :3].T + pose[:3, 3]


# ---------------------------------------------------------------------------------------------- output

def metres(value, digits=3):
    """A length as the files write it.

    Args:
        value: m.
        digits: decimals.
    Returns:
        text without trailing zeros ('0' for zero).
    """
    text = f'{value:.{digits}f}'.rstrip('0').rstrip('.')
    return '0' if text in ('', '-0') else text


def panda_yaml_block(capsules):
    """The `collision:` block of config/panda.yaml (its header comment, `collision:` and `capsules:`).

    Args:
        capsules: {link: fit} of the Panda.
    Returns:
        text (ends with a newline).
    """
    ratios = ', '.join(f"{link.removeprefix('panda_')} {fit['hull_ratio']:.2f}" for link, fit in capsules.items())
    lines = ["# Collision geometry: one capsule per link fitted to franka_description's collision meshes "
             '(example-robot-data', '# 6.0.0) by scripts/fit_capsules.py; it encloses every mesh vertex.  '
             'Capsule/hull volume:', f'# {ratios}.', 'collision:', '  capsules:']
    for link, fit in capsules.items():
        a, b = (', '.join(metres(v) for v in point) for point in (fit['a'], fit['b']))
        lines.append(f"    - {{link: {link}, a: [{a}], b: [{b}], radius: {metres(fit['radius'])}}}")
    return '\n'.join(lines) + '\n'


def urdf_collision(fit, indent='    '):
    """A URDF <collision> whose cylinder's axis is the capsule's segment, centred on its midpoint (a <sphere> at the
    point when the segment is one point).

    Args:
        fit: the capsule.
        indent: the <collision> line's indentation.
    Returns:
        text of the element (no trailing newline).
    """
    a, b = np.asarray(fit['a']), np.asarray(fit['b'])
    length = float(np.linalg.norm(b - a))
    rpy = rpy_of_z_axis((b - a) / length) if length > 0 else (0.0, 0.0, 0.0)
    xyz = ' '.join(metres(v, 4) for v in (a + b) / 2)
    rpy_text = ' '.join(metres(v, 9) for v in rpy)
    shape = (f'<cylinder radius="{metres(fit["radius"])}" length="{metres(length, 9)}"/>' if length > 0
             else f'<sphere radius="{metres(fit["radius"])}"/>')
    return (f'{indent}<collision>\n{indent}  <origin xyz="{xyz}" rpy="{rpy_text}"/>\n{indent}  <geometry>\n'
            f'{indent}    {shape}\n{indent}  </geometry>\n{indent}</collision>')


def fit_table(rows):
    """The fit table as text.

    Args:
        rows: [(arm, link, fit)].
    Returns:
        text.
    """
    lines = [f"{'arm':6} {'link':15} {'radius mm':>9} {'length mm':>9} {'excess mm':>9} {'capsule/hull':>12}"]
    for arm, link, fit in rows:
        length = float(np.linalg.norm(np.subtract(fit['b'], fit['a'])))
        lines.append(f"{arm:6} {link:15} {fit['radius'] * 1e3:9.0f} {length * 1e3:9.1f} {fit['excess'] * 1e3:9.3f} "
                     f"{fit['hull_ratio']:12.2f}")
    return '\n'.join(lines)


# ---------------------------------------------------------------------------------------------- writing

def write_panda_yaml(block):
    """Put the collision block into config/panda.yaml: in place of an earlier run's (its header comment, `collision:`,
    `capsules:` and their list; what follows, e.g. the `disabled:` list, is kept), else at the end.

    Args:
        block: output of panda_yaml_block.
    """
    lines = PANDA_YAML.read_text(encoding='utf-8').splitlines(keepends=True)
    if not any(line.startswith('collision:') for line in lines):
        PANDA_YAML.write_text(''.join(lines).rstrip('\n') + '\n' + block, encoding='utf-8')
        return
    headers = [i for i, line in enumerate(lines) if line.startswith(YAML_HEADER)]
    key = next(i for i, line in enumerate(lines) if line.startswith('collision:'))
    if not headers or headers[0] > key or not lines[key + 1:key + 2] == ['  capsules:\n']:
        raise SystemExit(f'{PANDA_YAML}: has a collision block not written by this script; remove it first')
    end = key + 2
    while end < len(lines) and lines[end].startswith('    '):
        end += 1
    lines[headers[0]:end] = [block]
    PANDA_YAML.write_text(''.join(lines), encoding='utf-8')


def write_urdf(path, capsules):
    """Replace each link's <collision> in one of our URDFs by its capsule's cylinder; the rest is kept unchanged.

    Args:
        path: the URDF.
        capsules: {link: fit}.
    """
    text = path.read_text(encoding='utf-8').replace(f'    {URDF_COMMENT}\n', '')
    for index, (link, fit) in enumerate(capsules.items()):
        pattern = re.compile(r'(<link name="' + re.escape(link) + r'">(?:(?!</link>).)*?)'
                             r'(^[ \t]*<collision>(?:(?!</link>).)*?</collision>)', re.S | re.M)
        match = pattern.search(text)
        if match is None:
            raise SystemExit(f'{path}: link {link} has no <collision> to replace')
        element = urdf_collision(fit)
        if index == 0:
            element = f'    {URDF_COMMENT}\n' + element
        text = text[:match.start(2)] + element + text[match.end(2):]
    path.write_text(text, encoding='utf-8')


def capsules_in_files():
    """The capsules as the written files give them, read by krpm_ros (load_arm, arm_from_urdf).

    Returns:
        {(arm, link): (a, b, radius)}.
    """
    arms = {'panda': load_arm(PANDA_YAML),
            **{name: arm_from_urdf(ours.read_text(encoding='utf-8'), *chain) for name, ours, _, chain in URDF_ARMS}}
    return {(name, arm.frames[c.frame]): (c.a, c.b, c.radius) for name, arm in arms.items() for c in arm.capsules}


# ---------------------------------------------------------------------------------------------- main

def arm_vertices():
    """Every arm link's collision vertices in our file's link frame, and the frame differences found.

    Returns:
        ([(arm, link, vertices)], [differences as text]), the links being each chain's frames with a collision
        mesh in the makers' URDF.
    """
    arms = [('panda', load_arm(PANDA_YAML), PANDA_MAKER_URDF, PANDA_CHAIN)]
    arms += [(name, arm_from_urdf(ours.read_text(encoding='utf-8'), *chain), maker, chain)
             for name, ours, maker, chain in URDF_ARMS]
    meshes, differences = [], []
    for name, ours, maker_urdf, chain in arms:
        offsets, found = frame_offsets(ours, arm_from_urdf(maker_urdf.read_text(encoding='utf-8'), *chain))
        meshes += [(name, link, apply(offsets[link], collision_vertices(maker_urdf, link)))
                   for link in dict.fromkeys(ours.frames) if has_collision_mesh(maker_urdf, link)]
        differences += [f'{name} {d}' for d in found]
    return meshes, differences


def check_written(meshes):
    """Reload the files and check every capsule encloses its mesh.

    Args:
        meshes: [(arm, link, vertices)] in our link frames.
    Returns:
        the number of links whose capsule leaves a vertex out (0: all enclose).
    """
    capsules = capsules_in_files()
    failures = 0
    for arm, link, vertices in meshes:
        a, b, radius = capsules[arm, link]
        excess = largest_excess(vertices, a, b, radius)
        failures += excess > 0
        print(f'check {arm:6} {link:15} excess {excess * 1e3:8.3f} mm {"ok" if excess <= 0 else "OUTSIDE"}')
    return failures


def main():
    """Fit, print and (with --write) write and check the capsules.

    Returns:
        exit status.
    """
    parser = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    parser.add_argument('--write', action='store_true',
                        help='write config/panda.yaml, config/ur5.urdf and config/xarm7.urdf')
    args = parser.parse_args()
    if not ROBOTS.is_dir():
        raise SystemExit(f'example-robot-data is not installed ({ROBOTS}): pip install -r requirements/bench.txt')
    meshes, differences = arm_vertices()
    print('link frames: ' + ('; '.join(differences) if differences else
                             'our files match the makers\' URDFs (every link, q = 0)'))
    rows = []
    for arm, link, vertices in meshes:
        fit = enclosing_capsule(vertices)._asdict()
        fit['hull_ratio'] = fit['volume'] / convex_hull_volume(vertices)
        rows.append((arm, link, fit))
    names = ['panda'] + [name for name, *_ in URDF_ARMS]
    fits = {name: {link: fit for arm, link, fit in rows if arm == name} for name in names}
    print(fit_table(rows))
    print('\n# config/panda.yaml\n' + panda_yaml_block(fits['panda']))
    for name, ours, _, _ in URDF_ARMS:
        print(f'<!-- {ours.relative_to(ROOT)} -->\n' + '\n'.join(f'<!-- {link} -->\n' + urdf_collision(fit, '')
                                                                for link, fit in fits[name].items()))
    if not args.write:
        return 0
    write_panda_yaml(panda_yaml_block(fits['panda']))
    for name, ours, _, _ in URDF_ARMS:
        write_urdf(ours, fits[name])
    print('wrote ' + ', '.join(str(path.relative_to(ROOT)) for path in [PANDA_YAML] + [a[1] for a in URDF_ARMS]))
    return 1 if check_written(meshes) else 0


if __name__ == '__main__':
    sys.exit(main())
