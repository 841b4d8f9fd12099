"""A URDF's collision meshes (core/meshes.py through core/arm_file.py): found as ROS finds them, read in the
formats makers ship, each link's mesh held by its capsule.

The judges are independent of the reader we use (trimesh): coal's mesh loader (assimp) reads the same files,
and coal's distance to the mesh's convex hull is what the capsule's distance must never exceed."""

import re
import struct

import coal
import numpy as np
import pytest

from krpm_ros.core.arm_file import ArmFileError, arm_from_dict, arm_from_urdf, load_arm
from krpm_ros.core.meshes import MeshError, largest_excess, mesh_path
import coal_reference
from conftest import CONFIG, DATA, MAKER_PANDA, ament_prefix
TETRAHEDRON = np.array([[0.0, 0.0, 0.0], [300.0, 0.0, 0.0], [0.0, 100.0, 0.0], [0.0, 0.0, 50.0]])  # mm
FACES = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def coal_vertices(path, scale=(1.0, 1.0, 1.0)):
    """The vertices of a mesh file as coal's loader (assimp) reads them."""
    return np.asarray(coal.MeshLoader().load(str(path), np.asarray(scale, dtype=float)).vertices())


def write_binary_stl(path, vertices):
    """A binary STL as its format is documented (80-byte header, count, 50 bytes a triangle), by hand."""
    with open(path, 'wb') as f:
        f.write(b'krpm_ros test'.ljust(80, b' ') + struct.pack('<I', len(FACES)))
        for face in FACES:
            f.write(struct.pack('<12fH', 0, 0, 0, *np.ravel(vertices[list(face)]), 0))


def write_ascii_stl(path, vertices):
    facets = ''.join('facet normal 0 0 0\n outer loop\n' + ''.join(f'  vertex {x} {y} {z}\n' for x, y, z in
                                                                     vertices[list(face)]) + ' endloop\nendfacet\n'
                     for face in FACES)
    path.write_text(f'solid t\n{facets}endsolid t\n')


def write_obj(path, vertices):
    path.write_text(''.join(f'v {x} {y} {z}\n' for x, y, z in vertices) +
                    ''.join(f'f {a + 1} {b + 1} {c + 1}\n' for a, b, c in FACES))


def write_ply(path, vertices):
    """A binary little-endian PLY (Stanford Polygon format: a text header, then the vertex and face lists)."""
    header = (f'ply\nformat binary_little_endian 1.0\nelement vertex {len(vertices)}\nproperty float x\n'
              f'property float y\nproperty float z\nelement face {len(FACES)}\n'
              'property list uchar int vertex_indices\nend_header\n')
    with open(path, 'wb') as f:
        f.write(header.encode('ascii'))
        f.write(b''.join(struct.pack('<3f', *v) for v in vertices))
        f.write(b''.join(struct.pack('<B3i', 3, *face) for face in FACES))


def write_dae(path, vertices):
    """A COLLADA 1.4.1 file with one triangle mesh and a scene node."""
    numbers = ' '.join(str(v) for v in np.ravel(vertices))
    path.write_text(f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="m"><mesh>
    <source id="m-p"><float_array id="m-a" count="{vertices.size}">{numbers}</float_array>
      <technique_common><accessor source="#m-a" count="{len(vertices)}" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="m-v"><input semantic="POSITION" source="#m-p"/></vertices>
    <triangles count="{len(FACES)}"><input semantic="VERTEX" source="#m-v" offset="0"/>
      <p>{' '.join(str(i) for face in FACES for i in face)}</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#m"/></node></visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
""")


def one_joint_urdf(collision, base_collision=''):
    """A URDF of one revolute joint whose moving link has the given <collision> body."""
    return f"""<robot name="r">
      <link name="base">{base_collision}</link>
      <link name="l1"><collision>{collision}</collision></link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.3"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/></joint>
    </robot>"""


def test_the_makers_panda_urdf_and_meshes_give_the_shipped_capsules(example_robot_data, panda):
    # The URDF as franka_description writes it: package://example-robot-data/... meshes, resolved by the ament index
    arm = arm_from_urdf(MAKER_PANDA.read_text(), 'panda_link0', 'panda_link8', str(MAKER_PANDA))
    assert arm.unread_geometry == ()
    assert [arm.frames[c.frame] for c in arm.capsules] == [panda.frames[c.frame] for c in panda.capsules]
    for ours, shipped in zip(arm.capsules, panda.capsules):  # config/panda.yaml's, written by scripts/fit_capsules.py
        np.testing.assert_allclose([ours.a, ours.b], [shipped.a, shipped.b], atol=1e-12)
        assert ours.radius == shipped.radius
    # Every vertex inside, the vertices read by assimp
    for frame in range(8):
        vertices = coal_vertices(DATA / 'panda_description' / 'meshes' / 'collision' / f'link{frame}.stl')
        (capsule,) = [c for c in arm.capsules if c.frame == frame]
        assert largest_excess(vertices, capsule.a, capsule.b, capsule.radius) <= 0


@pytest.mark.parametrize('name, maker, base, tip', [
    ('ur5', 'ur_description/urdf/ur5_joint_limited_robot.urdf', 'base_link', 'tool0'),
    ('xarm7', 'xarm_description/urdf/xarm7.urdf', 'link_base', 'link7')])
def test_the_makers_ur5_and_xarm7_meshes_give_the_shipped_cylinders(example_robot_data, name, maker, base, tip):
    # README: config/ur5.urdf's and config/xarm7.urdf's capsules (cylinders of length |b - a|) are fitted to
    # ur_description's and xarm_description's meshes the same way; each holds every vertex, as assimp reads them
    path = DATA / maker
    arm = arm_from_urdf(path.read_text(), base, tip, str(path))
    shipped = arm_from_urdf((CONFIG / f'{name}.urdf').read_text(), base, tip, str(CONFIG / f'{name}.urdf'))
    assert arm.unread_geometry == () and len(arm.capsules) == len(shipped.capsules) == arm.n + 1
    for ours, theirs in zip(arm.capsules, shipped.capsules):
        assert ours.frame == theirs.frame and ours.radius == theirs.radius
        np.testing.assert_allclose([ours.a, ours.b], [theirs.a, theirs.b], atol=1e-8)
    # every vertex inside, in its link's frame (the makers' collision elements have no origin), read by assimp
    meshes = re.findall(r'<collision>\s*<geometry>\s*<mesh filename="package://example-robot-data/robots/([^"]+)"',
                        path.read_text())
    assert len(meshes) == arm.n + 1
    for capsule, mesh in zip(shipped.capsules, meshes):
        assert largest_excess(coal_vertices(DATA / mesh), capsule.a, capsule.b, capsule.radius) <= 0, mesh


def test_a_mesh_capsule_is_never_farther_than_the_meshes_hull(example_robot_data):
    # coal's distance from probe spheres to each Panda link's convex hull bounds the capsule's from above
    arm = arm_from_urdf(MAKER_PANDA.read_text(), 'panda_link0', 'panda_link8', str(MAKER_PANDA))
    rng = np.random.default_rng(5)
    largest_gap = []
    for capsule in arm.capsules:
        points = coal.StdVec_Vec3s()
        points.extend(list(coal_vertices(DATA / 'panda_description' / 'meshes' / 'collision' /
                                         f'link{capsule.frame}.stl')))
        hull = (coal.Convex.convexHull(points, False, ''), coal.Transform3s())
        gaps = []
        for centre in capsule.a + rng.normal(size=(200, 3)) * 0.3:
            probe = coal_reference.capsule(centre, centre, 0.01)
            theirs = coal_reference.distance(hull, probe)
            ours = coal_reference.distance(coal_reference.capsule(capsule.a, capsule.b, capsule.radius), probe)
            if theirs > 1e-3:
                gaps.append(theirs - ours)
        assert min(gaps) >= -1e-6
        largest_gap.append(max(gaps))
    print(f'capsule nearer than the hull by at most {max(largest_gap) * 1e3:.0f} mm', end=' ')


def test_the_panda_capsules_are_2_2_to_3_4_times_their_meshes_hulls(panda):
    # README: the capsules fitted to franka_description's meshes are 2.2-3.4 times the volume of each mesh's
    # convex hull (coal's qhull, on the vertices assimp reads): what a capsule costs in clearance
    ratios = []
    for capsule in panda.capsules:
        points = coal.StdVec_Vec3s()
        points.extend(list(coal_vertices(DATA / 'panda_description' / 'meshes' / 'collision' /
                                         f'link{capsule.frame}.stl')))
        hull = coal.Convex.convexHull(points, True, 'Qt').computeVolume()
        length = np.linalg.norm(np.subtract(capsule.b, capsule.a))
        ratios.append((np.pi * capsule.radius ** 2 * length + 4 / 3 * np.pi * capsule.radius ** 3) / hull)
    print(f'capsule / hull volume {min(ratios):.2f} .. {max(ratios):.2f}', end=' ')
    assert 2.2 <= min(ratios) and max(ratios) < 3.45


@pytest.mark.parametrize('writer, name', [(write_binary_stl, 'm.stl'), (write_ascii_stl, 'm.STL'),
                                          (write_obj, 'm.obj'), (write_ply, 'm.ply'), (write_dae, 'm.dae')])
def test_each_format_makers_ship_is_read_as_assimp_reads_it(tmp_path, writer, name):
    writer(tmp_path / name, TETRAHEDRON)
    np.testing.assert_allclose(np.unique(coal_vertices(tmp_path / name), axis=0), np.unique(TETRAHEDRON, axis=0),
                               atol=1e-4)
    # A mesh in mm with the URDF's scale, placed by the <collision> origin, in the link's frame
    urdf = one_joint_urdf(f'<origin xyz="0.1 0 0" rpy="0 0 1.5707963267948966"/>'
                          f'<geometry><mesh filename="{name}" scale="0.001 0.001 0.001"/></geometry>')
    (tmp_path / 'r.urdf').write_text(urdf)
    (tmp_path / 'r.yaml').write_text('kind: urdf\nurdf: r.urdf\nbase_link: base\ntip_link: l1\n')
    arm = load_arm(tmp_path / 'r.yaml')  # the mesh path is relative to the URDF's folder
    (capsule,) = arm.capsules
    placed = TETRAHEDRON * 1e-3 @ np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]) + [0.1, 0, 0]
    assert capsule.frame == 1 and largest_excess(placed, capsule.a, capsule.b, capsule.radius) <= 0
    axis = (capsule.b - capsule.a) / np.linalg.norm(capsule.b - capsule.a)
    assert abs(axis[1]) > 0.95 and capsule.radius < 0.1  # the 0.3 m side, turned onto y; the scale applied


def test_mesh_paths_as_ros_resolves_them(tmp_path, monkeypatch):
    write_binary_stl(tmp_path / 'm.stl', TETRAHEDRON * 1e-3)
    assert mesh_path(f'file://{tmp_path}/m.stl') == tmp_path / 'm.stl'
    assert mesh_path('m.stl', tmp_path) == tmp_path / 'm.stl'
    prefix = ament_prefix(tmp_path / 'install', 'my_description', tmp_path)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    assert mesh_path('package://my_description/m.stl').resolve() == tmp_path / 'm.stl'
    for filename, reason in [('package://other_description/m.stl', "package 'other_description' is not installed "
                              rf'\(AMENT_PREFIX_PATH: {prefix}\); source its workspace'),
                             ('package://my_description/none.stl', 'no such file'),
                             ('m.stl', 'a relative path in a URDF string; use package:// or file://'),
                             ('http://host/m.stl', r'http:// is not supported')]:
        with pytest.raises(MeshError, match=reason):
            mesh_path(filename)


def test_a_mesh_that_cannot_be_read_is_named_and_the_rest_is_kept(tmp_path):
    (tmp_path / 'bad.stl').write_text('not a mesh')
    urdf = one_joint_urdf('<geometry><mesh filename="package://absent_description/meshes/l1.stl"/></geometry>',
                          f'<collision><geometry><mesh filename="file://{tmp_path}/bad.stl"/></geometry></collision>'
                          '<collision><geometry><sphere radius="0.1"/></geometry></collision>')
    arm = arm_from_urdf(urdf, 'base', 'l1')
    assert [(c.frame, c.radius) for c in arm.capsules] == [(0, 0.1)]
    first, second = arm.unread_geometry
    assert first == f"robot_description: link 'base' has no collision geometry from {tmp_path}/bad.stl: the mesh has " \
                    'no vertices'
    assert second.startswith("robot_description: link 'l1' has no collision geometry from "
                             "package://absent_description/meshes/l1.stl: package 'absent_description' is not "
                             'installed')


def test_a_shape_urdf_does_not_define_is_named_not_dropped_silently():
    arm = arm_from_urdf(one_joint_urdf('<geometry><capsule radius="0.05" length="0.2"/></geometry>'), 'base', 'l1')
    assert arm.capsules == () and arm.unread_geometry == (
        "robot_description: link 'l1' has no collision geometry from <capsule>: not a URDF shape (box, cylinder, "
        'sphere, mesh)',)


def test_an_arm_file_that_gives_capsules_reads_no_mesh(tmp_path):
    (tmp_path / 'r.urdf').write_text(one_joint_urdf('<geometry><mesh filename="package://absent/l1.stl"/></geometry>'))
    arm = arm_from_dict({'kind': 'urdf', 'urdf': 'r.urdf', 'base_link': 'base', 'tip_link': 'l1',
                         'collision': {'capsules': [{'link': 'l1', 'a': [0, 0, 0], 'b': [0, 0, 0.2], 'radius': 0.05}]}},
                        str(tmp_path / 'r.yaml'))
    assert arm.unread_geometry == () and [c.radius for c in arm.capsules] == [0.05]


def test_a_mesh_scale_that_is_not_three_numbers_is_refused():
    with pytest.raises(ArmFileError, match=r"link 'l1' collision mesh scale: must be 3 numbers \(got '0.001'\)"):
        arm_from_urdf(one_joint_urdf('<geometry><mesh filename="m.stl" scale="0.001"/></geometry>'), 'base', 'l1')


def test_links_fixed_along_the_chain_bring_their_geometry():
    # As ur_description does it: base_link -> base_link_inertia (fixed, turned) carries the base's mesh; a link
    # fixed between two joints rides the first one's frame
    urdf = """<robot name="r">
      <link name="base_link"/>
      <link name="base_link_inertia"><collision><origin xyz="0 0 0.1"/>
        <geometry><cylinder radius="0.05" length="0.2"/></geometry></collision></link>
      <link name="l1"/>
      <link name="flange"><collision><geometry><sphere radius="0.04"/></geometry></collision></link>
      <link name="l2"/>
      <joint name="f0" type="fixed"><parent link="base_link"/><child link="base_link_inertia"/>
        <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/></joint>
      <joint name="j1" type="revolute"><parent link="base_link_inertia"/><child link="l1"/><origin xyz="0 0 0.3"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/></joint>
      <joint name="f1" type="fixed"><parent link="l1"/><child link="flange"/><origin xyz="0.2 0 0"/></joint>
      <joint name="j2" type="revolute"><parent link="flange"/><child link="l2"/><origin xyz="0.1 0 0"/>
        <axis xyz="0 1 0"/><limit lower="-1" upper="1" velocity="1"/></joint>
    </robot>"""
    arm = arm_from_urdf(urdf, 'base_link', 'l2')
    cylinder, sphere = arm.capsules
    # The inertia link is turned 90 deg about y: its z axis is the base's x
    assert cylinder.frame == 0
    np.testing.assert_allclose([cylinder.a, cylinder.b], [[0, 0, 0], [0.2, 0, 0]], atol=1e-12)
    assert sphere.frame == 1 and sphere.radius == 0.04
    np.testing.assert_allclose(sphere.a, [0.2, 0, 0], atol=1e-12)
