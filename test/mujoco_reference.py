"""MuJoCo's own collision detection as a judge of the collision tests: the arm of krpm_ros.sim.model with its
capsules as geoms and the obstacles as static geoms, and the contacts MuJoCo finds at a configuration."""

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from krpm_ros.core.collision import BOX, SPHERE, CollisionModel
from krpm_ros.core.rotations import matrix_quaternion
from krpm_ros.sim.model import default_inertias, mjcf


def _numbers(values):
    return ' '.join(f'{v:.17g}' for v in values)


def _quaternion(rotation):
    x, y, z, w = matrix_quaternion(rotation)
    return _numbers((w, x, y, z))


class ContactJudge:
    """The arm's capsules and the scene's obstacles (fixed in the base frame) in MuJoCo.

    model: the CollisionModel, with its scene: the pairs it checks are the contacts counted.
    """

    def __init__(self, model: CollisionModel):
        arm = model.arm
        root = ET.fromstring(mjcf(arm, default_inertias(arm), np.full(arm.n, 1000.0), 0.1, 1000.0))
        bodies = [root.find('worldbody'), *root.iter('body')]  # frame i's body: 0 the world, i the link of joint i
        self.geoms = {}  # MuJoCo geom name: ('capsule', index) or ('obstacle', index)
        for i, c in enumerate(arm.capsules):
            frame = min(c.frame, arm.n)
            a, b = (c.a, c.b) if c.frame <= arm.n else (arm.tip[:3, :3] @ p + arm.tip[:3, 3] for p in (c.a, c.b))
            name = f'capsule{i}'
            if np.allclose(a, b):
                ET.SubElement(bodies[frame], 'geom', name=name, type='sphere', pos=_numbers(a), size=f'{c.radius}')
            else:
                ET.SubElement(bodies[frame], 'geom', name=name, type='capsule', fromto=_numbers((*a, *b)),
                              size=f'{c.radius}')
            self.geoms[name] = ('capsule', i)
        for k, o in enumerate(model.scene_arrays.obstacles):
            assert o.frame == 0, 'the judge places obstacles of the base frame'
            half = o.half
            size = half if o.shape == BOX else (half[0],) if o.shape == SPHERE else (half[1], half[0])
            name = f'obstacle{k}'
            ET.SubElement(bodies[0], 'geom', name=name, type={BOX: 'box', SPHERE: 'sphere'}.get(o.shape, 'cylinder'),
                          pos=_numbers(o.centre), quat=_quaternion(o.rotation), size=_numbers(size))
            self.geoms[name] = ('obstacle', k)
        self.model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding='unicode'))
        self.data = mujoco.MjData(self.model)
        self.checked = {frozenset(('capsule', int(i)) for i in pair) for pair in model.pairs}  # self pairs checked
        self.checked_pairs = model.pairs

    def contacts(self, q: np.ndarray) -> list[tuple[str, str, float]]:
        """The contacts MuJoCo finds at q between geoms of a pair krpm_ros checks: an obstacle and a capsule,
        or two capsules of a checked self pair.

        Args:
            q: (n,) joint angles, rad.
        Returns:
            [(geom, geom, penetration distance, m (< 0))].
        """
        self.data.qpos[:] = q
        mujoco.mj_forward(self.model, self.data)
        found = []
        for contact in self.data.contact[:self.data.ncon]:
            first, second = (mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, g)
                             for g in (contact.geom1, contact.geom2))
            kinds = {self.geoms.get(first), self.geoms.get(second)}
            scene = {kind for kind, _ in filter(None, kinds)} == {'capsule', 'obstacle'}
            if (scene or frozenset(kinds) in self.checked) and contact.dist < 0.0:
                found.append((first, second, float(contact.dist)))
        return found
