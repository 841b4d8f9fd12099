"""The MuJoCo model (MJCF) of an Arm: its chain of bodies, their inertia, the joints' reach limits and drives.

One body per joint, placed by the joint's origin, with a hinge about its axis; the reach limits are
MuJoCo joint limits (a stiff constraint: the hard stops), each body is gravity-compensated
(`gravcomp`, counted in the joint's drive force as a real arm's controller does), and each joint
has viscous damping, a rotor inertia (armature) and its drive's effort limit.  Two actuators per
joint make the drives of the command interfaces (krpm_ros.sim.simulator sets their gains):
`position_<joint>`, kp (ctrl - q), and `velocity_<joint>`, kv (ctrl - qdot).

Inertia: a URDF link's <inertial> (in the frame of the link the joint moves, as URDF gives it);
a link without one (arm files, the planar KRPM, URDFs without inertial data) is a uniform rod of
DEFAULT_LINK_MASS and radius DEFAULT_LINK_RADIUS from its joint to the next joint (or the hand):
the planar KRPM's unit links are 1 kg rods 1 m long.
"""

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml

from krpm_ros.core.arm import Arm
from krpm_ros.core.rotations import matrix_quaternion, rpy_matrix

DEFAULT_LINK_MASS = 1.0  # kg, a link without inertial data
DEFAULT_LINK_RADIUS = 0.05  # m, of that link's rod
DEFAULT_EFFORT_LIMIT = 1000.0  # N m, a joint without an effort limit (arm files): a stiff drive
ARMATURE = 0.01  # kg m^2, each joint's rotor inertia (keeps a light wrist well conditioned)
LIMIT_TIME_CONSTANT = 0.004  # s, of the reach-limit constraint (MuJoCo solreflimit): a hard stop


class LinkInertia(NamedTuple):
    """A link's mass, centre of mass (3,) and inertia about it (3, 3), in its joint's frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def rod_inertia(start: np.ndarray, end: np.ndarray, mass: float = DEFAULT_LINK_MASS,
                radius: float = DEFAULT_LINK_RADIUS) -> LinkInertia:
    """A uniform solid cylinder from `start` to `end`.

    About its centre: m r^2 / 2 about its axis, m (3 r^2 + L^2) / 12 across it.

    Args:
        start, end: (3,) its ends, m, in the joint's frame.
        mass: kg.  radius: m.
    Returns:
        The LinkInertia.
    """
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    length = np.linalg.norm(end - start)
    u = (end - start) / length if length > 1e-12 else np.array([1.0, 0.0, 0.0])
    along, across = mass * radius ** 2 / 2.0, mass * (3.0 * radius ** 2 + length ** 2) / 12.0
    inertia = across * (np.eye(3) - np.outer(u, u)) + along * np.outer(u, u)
    return LinkInertia(mass, (start + end) / 2.0, inertia)


def default_inertias(arm: Arm) -> list[LinkInertia]:
    """Each link as a rod from its joint to the next joint (the last: to the hand).

    Args:
        arm: the arm.
    Returns:
        n LinkInertia.
    """
    return [rod_inertia(np.zeros(3), end) for end in arm.link_ends]


class UrdfDynamics(NamedTuple):
    """What a URDF says of the dynamics of an arm's joints: the links' inertia and the efforts."""

    inertias: list
    effort_limits: np.ndarray


def urdf_dynamics(xml: str, arm: Arm) -> UrdfDynamics:
    """The <inertial> of the link each joint of `arm` moves, and the joint's <limit effort>.

    A link without <inertial> gets default_inertias' rod, a joint without an effort DEFAULT_EFFORT_LIMIT.

    Args:
        xml: the URDF the arm was built from (krpm_ros.core.arm_file.arm_from_urdf).
        arm: the arm.
    Returns:
        The UrdfDynamics.
    """
    robot = ET.fromstring(xml)
    joints = {j.get('name'): j for j in robot.iter('joint')}
    links = {link.get('name'): link for link in robot.iter('link')}
    inertias, efforts = default_inertias(arm), np.full(arm.n, DEFAULT_EFFORT_LIMIT)
    for i, name in enumerate(arm.joint_names):
        joint = joints[name]
        limit = joint.find('limit')
        if limit is not None and float(limit.get('effort', 0)) > 0:
            efforts[i] = float(limit.get('effort'))
        inertial = links[joint.find('child').get('link')].find('inertial')
        if inertial is not None:
            inertias[i] = _inertial(inertial)
    return UrdfDynamics(inertias, efforts)


def _inertial(element) -> LinkInertia:
    origin = element.find('origin')
    xyz = np.fromstring(origin.get('xyz', '0 0 0'), sep=' ') if origin is not None else np.zeros(3)
    R = rpy_matrix(np.fromstring(origin.get('rpy', '0 0 0'), sep=' ')) if origin is not None else np.eye(3)
    i = {k: float(v) for k, v in element.find('inertia').attrib.items()}
    local = np.array([[i['ixx'], i['ixy'], i['ixz']], [i['ixy'], i['iyy'], i['iyz']], [i['ixz'], i['iyz'], i['izz']]])
    return LinkInertia(float(element.find('mass').get('value')), xyz, R @ local @ R.T)


def arm_file_urdf(path: Path) -> str | None:
    """The URDF text behind an arm file of `kind: urdf`, or None for another kind.

    Args:
        path: the arm file (already loaded once: it is valid).
    Returns:
        The URDF, or None.
    """
    data = yaml.safe_load(Path(path).read_text())
    if data.get('kind') != 'urdf':
        return None
    urdf = Path(data['urdf'])
    return (urdf if urdf.is_absolute() else Path(path).parent / urdf).read_text()


def _numbers(values) -> str:
    return ' '.join(f'{v:.17g}' for v in values)


def mjcf(arm: Arm, inertias: list, effort_limits: np.ndarray, damping: float, physics_rate: float) -> str:
    """The MJCF text of the arm.

    Args:
        arm: the arm (origins, axes, limits).
        inertias: n LinkInertia (urdf_dynamics, default_inertias).
        effort_limits: (n,) largest drive torque of each joint, N m (gravity compensation included).
        damping: viscous damping of every joint, N m s/rad.
        physics_rate: the physics step rate, Hz.
    Returns:
        The MJCF document.
    """
    root = ET.Element('mujoco', model=arm.name)
    ET.SubElement(root, 'compiler', angle='radian')
    # implicitfast: the drives' and the damping's velocity terms are integrated implicitly (stable at high gain)
    ET.SubElement(root, 'option', timestep=f'{1.0 / physics_rate:.17g}', integrator='implicitfast',
                  gravity='0 0 -9.81')
    parent = ET.SubElement(root, 'worldbody')
    for i, name in enumerate(arm.joint_names):
        T, link = arm.origins[i], inertias[i]
        x, y, z, w = matrix_quaternion(T[:3, :3])
        parent = ET.SubElement(parent, 'body', name=f'link_{name}', pos=_numbers(T[:3, 3]),
                               quat=_numbers((w, x, y, z)), gravcomp='1')
        I = link.inertia
        ET.SubElement(parent, 'inertial', pos=_numbers(link.com), mass=f'{link.mass:.17g}',
                      fullinertia=_numbers((I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])))
        limited = bool(np.isfinite(arm.lower[i]) and np.isfinite(arm.upper[i]))
        joint = dict(name=name, type='hinge', axis=_numbers(arm.axes[i]), damping=f'{damping:.17g}',
                     armature=f'{ARMATURE:.17g}', actuatorgravcomp='true', actuatorfrclimited='true',
                     actuatorfrcrange=_numbers((-effort_limits[i], effort_limits[i])))
        if limited:
            joint.update(limited='true', range=_numbers((arm.lower[i], arm.upper[i])),
                         solreflimit=f'{LIMIT_TIME_CONSTANT:.17g} 1')
        ET.SubElement(parent, 'joint', **joint)
    actuators = ET.SubElement(root, 'actuator')
    for kind in ('position', 'velocity'):
        for name in arm.joint_names:
            ET.SubElement(actuators, 'general', name=f'{kind}_{name}', joint=name, biastype='affine',
                          gainprm='0', biasprm='0 0 0')
    return ET.tostring(root, encoding='unicode')
