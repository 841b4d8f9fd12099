"""The arm model: a serial chain of revolute joints, planar (task X, Z, P) or spatial (6-D).

Every arm is stored the same way, as URDF describes a chain: each joint has a
fixed origin transform from the previous joint frame (or the base) and a unit
axis in its own frame; a fixed tip transform places the hand after the last
joint.  A planar KRPM arm is the special case of pitch joints (axis +Y) spaced
along the link's x-axis, so the same kinematics serves both kinds; the kind
only selects which rows of the 6-D Jacobian form the task space.
"""

from dataclasses import dataclass, replace
from functools import cached_property
from typing import NamedTuple, Optional, Sequence

import numpy as np

from krpm_ros.core.kernels import ARM_LAYOUT

PLANAR = 'planar'
SPATIAL = 'spatial'

# Rows of the 6-D twist [vx, vy, vz, wx, wy, wz] that form each task space, and the names of its axes.
TASK_ROWS = {PLANAR: (0, 2, 4), SPATIAL: (0, 1, 2, 3, 4, 5)}
AXIS_NAMES = {PLANAR: ('x', 'z', 'pitch'), SPATIAL: ('x', 'y', 'z', 'rx', 'ry', 'rz')}
AXIS_GROUPS = {'position': ('x', 'y', 'z'), 'orientation': ('rx', 'ry', 'rz', 'pitch')}  # of either kind

PLANAR_JOINTS = range(3, 11)  # the paper's KRPM has 3 to 10 pitch joints


class Capsule(NamedTuple):
    """A capsule of the arm's collision geometry: the points within `radius` of the segment a-b (a sphere
    when a == b), fixed in one frame of the chain.

    frame: the index in Arm.frames (0: the base, i: the link joint i moves, n + 1: the tip).
    a, b: (3,) the segment's ends in that frame, m.  radius: m (>= 0).
    """

    frame: int
    a: np.ndarray
    b: np.ndarray
    radius: float


def transform(rotation: Optional[np.ndarray] = None, translation: Optional[Sequence[float]] = None) -> np.ndarray:
    """A 4x4 homogeneous transform.

    Args:
        rotation: (3, 3) rotation matrix; None for the identity.
        translation: (3,) translation, m; None for zero.

    Returns:
        (4, 4) [[R, t], [0, 1]].
    """
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if translation is not None:
        T[:3, 3] = translation
    return T


@dataclass(frozen=True, eq=False)
class Arm:
    """A serial arm of n revolute joints.

    Attributes:
        name: label of the arm.
        kind: PLANAR (task X, Z, P; m = 3) or SPATIAL (position + orientation; m = 6).
        joint_names: n names, the order of every joint array in krpm_ros.
        origins: (n, 4, 4) fixed transform from the previous joint frame to each joint.
        axes: (n, 3) unit rotation axis of each joint, in its own frame.
        tip: (4, 4) fixed transform from the last joint frame to the hand.
        lower, upper: (n,) joint reach limits, rad (may be -inf / inf for continuous joints).
        velocity_limits: (n,) largest joint rates, rad/s (inf = none).
        default_positions: (n,) a start configuration, rad.
        base_frame, tip_frame: frame names of the base and the hand.
        acceleration_limits: (n,) largest rates of change of the joint rates, rad/s^2 (inf = none;
            None: none for every joint).
        link_names: n names of the frame each joint moves (a URDF joint's child link); empty: link1..link<n>.
        task_axes: the controlled axes of the task, names of AXIS_NAMES[kind] in its order; empty: all of
            them (see controlling).
        capsules: the collision geometry, Capsules; empty: none (no self-collision checks).
        disabled_collisions: pairs of frame indices (in Arm.frames) whose capsules are never checked against
            each other (MoveIt's disabled collisions: they can never collide or always touch), besides the
            pairs of one frame and of adjacent frames, which never are.
        unread_geometry: why a URDF <collision> gave no capsule (a mesh not found or not readable), one text
            each; the nodes log them at start, as MoveIt does for a mesh it cannot load.
    """

    name: str
    kind: str
    joint_names: tuple
    origins: np.ndarray
    axes: np.ndarray
    tip: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity_limits: np.ndarray
    default_positions: np.ndarray
    base_frame: str = 'base_link'
    tip_frame: str = 'hand'
    acceleration_limits: np.ndarray = None
    link_names: tuple = ()
    task_axes: tuple = ()
    capsules: tuple = ()
    disabled_collisions: tuple = ()
    unread_geometry: tuple = ()

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def m(self) -> int:
        """Dimension of the task space (of the controlled axes)."""
        return len(self._rows)

    @property
    def rows(self) -> np.ndarray:
        """Rows (int array) of the 6-D Jacobian and twist that make the task space."""
        return self._rows

    @property
    def translation_dim(self) -> int:
        """Components of a task vector that are translation (m), the first ones; the rest are rotation (rad)."""
        return int(np.sum(self._rows < 3))

    @property
    def task_index(self) -> np.ndarray:
        """Where the controlled axes are in a task vector of all of the kind's axes (int array)."""
        return self._task_index

    def controlling(self, axes: str) -> 'Arm':
        """This arm with only some task axes controlled: the RRL solves those rows of J (eq. 2), and the
        axes freed add redundancy the weights can use.

        Args:
            axes: names of AXIS_NAMES[kind] and the groups of AXIS_GROUPS ('position', 'orientation'),
                separated by spaces or commas, in any order; empty or 'all': every axis.
        Returns:
            The Arm (the same kinematics and limits); raises ValueError naming an unknown axis.

        Example: the Panda's hand positioned, its orientation free: 3 task rows for 7 joints.

        >>> from krpm_ros.core.arm_file import find_arm_file, load_arm
        >>> panda = load_arm(find_arm_file('panda.yaml')).controlling('position')
        >>> panda.task_axes, panda.m, panda.translation_dim
        (('x', 'y', 'z'), 3, 3)
        """
        names = AXIS_NAMES[self.kind]
        words = [word for word in axes.replace(',', ' ').split() if word != 'all']
        chosen = set()
        for word in words:
            group = [name for name in AXIS_GROUPS.get(word, (word,)) if name in names]
            if not group:
                raise ValueError(f"task_axes: unknown axis '{word}' (a {self.kind} arm's: {', '.join(names)}, or "
                                 f"position, orientation, all)")
            chosen.update(group)
        return replace(self, task_axes=tuple(name for name in names if name in chosen) if words else ())

    @cached_property
    def layout(self) -> tuple:
        """The arm as the compiled kernels take it: one tuple of the fields kernels.ARM_LAYOUT names."""
        return tuple(getattr(self, name) for name in ARM_LAYOUT)

    def __post_init__(self):
        if self.acceleration_limits is None:
            object.__setattr__(self, 'acceleration_limits', np.full(len(self.joint_names), np.inf))
        # The compiled kinematics take contiguous float arrays; fix the layout once here.
        for name in ('origins', 'axes', 'tip', 'lower', 'upper', 'velocity_limits', 'default_positions',
                     'acceleration_limits'):
            object.__setattr__(self, name, np.ascontiguousarray(getattr(self, name), dtype=float))
        names = AXIS_NAMES[self.kind]
        index = [names.index(name) for name in self.task_axes] if self.task_axes else range(len(names))
        object.__setattr__(self, '_task_index', np.array(index, dtype=int))
        object.__setattr__(self, '_rows', np.array(TASK_ROWS[self.kind])[self._task_index])
        object.__setattr__(self, 'link_names', tuple(self.link_names or (f'link{i + 1}' for i in range(self.n))))

    @property
    def frames(self) -> tuple:
        """The frames of the chain, in the order of kinematics.chain_frames: base, each joint's link, tip."""
        return (self.base_frame, *self.link_names, self.tip_frame)

    @property
    def link_ends(self) -> list:
        """Where each link ends in its own frame: the next joint's origin (the last link's, the hand's), (3,) m."""
        return [T[:3, 3] for T in self.origins[1:]] + [self.tip[:3, 3]]

    def search_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), rad: where joint angles are searched or drawn at random, the reach limits, and
        -pi..pi for a joint without both (a continuous joint)."""
        finite = np.isfinite(self.lower) & np.isfinite(self.upper)
        return np.where(finite, self.lower, -np.pi), np.where(finite, self.upper, np.pi)

    def reach(self) -> float:
        """An upper bound of the distance from the first joint to the hand: the sum of the link offsets, m."""
        offsets = [np.linalg.norm(T[:3, 3]) for T in self.origins[1:]]
        return float(sum(offsets) + np.linalg.norm(self.tip[:3, 3]))


def planar_arm(link_lengths: Sequence[float], lower: Sequence[float], upper: Sequence[float],
               velocity_limits: Sequence[float], default_positions: Sequence[float],
               joint_names: Optional[Sequence[str]] = None, name: str = 'krpm', base_frame: str = 'base_link',
               tip_frame: str = 'hand', acceleration_limits: Optional[Sequence[float]] = None,
               link_names: Optional[Sequence[str]] = None) -> Arm:
    """A planar KRPM arm: pitch joints about +Y, link k of length l_k along its x-axis.

    With phi_k = q_1 + ... + q_k the hand is at X = sum l_k cos phi_k,
    Z = -sum l_k sin phi_k, with pitch P = phi_n (eq. 1; DESIGN.md conventions).

    Args:
        link_lengths: (n,) l_k, m.
        lower, upper: (n,) joint reach limits, rad.
        velocity_limits: (n,) largest joint rates, rad/s.
        default_positions: (n,) a start configuration, rad.
        joint_names: n names; None for joint1..joint<n>.
        name, base_frame, tip_frame: the arm's label and frame names.
        acceleration_limits: (n,) largest rates of change of the joint rates, rad/s^2; None for none.
        link_names: n names of the links the joints move; None for link1..link<n>.

    Returns:
        The Arm (kind PLANAR).
    """
    lengths = np.asarray(link_lengths, dtype=float)
    n = len(lengths)
    offsets = np.concatenate([[0.0], lengths[:-1]])
    origins = np.array([transform(translation=(d, 0.0, 0.0)) for d in offsets])
    return Arm(
        name=name, kind=PLANAR,
        joint_names=tuple(joint_names or (f'joint{i + 1}' for i in range(n))),
        origins=origins, axes=np.tile([0.0, 1.0, 0.0], (n, 1)),
        tip=transform(translation=(lengths[-1], 0.0, 0.0)),
        lower=np.asarray(lower, dtype=float), upper=np.asarray(upper, dtype=float),
        velocity_limits=np.asarray(velocity_limits, dtype=float),
        default_positions=np.asarray(default_positions, dtype=float),
        base_frame=base_frame, tip_frame=tip_frame, acceleration_limits=acceleration_limits,
        link_names=tuple(link_names or ()))
