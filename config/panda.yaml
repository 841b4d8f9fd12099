# Franka Emika Panda, 7 revolute joints, from the published franka_description
# URDF (panda_arm.xacro): joint origins, axes, position and velocity limits;
# acceleration limits from Franka's robot and interface specifications (not in the URDF).
# The hand frame is the flange (panda_link8), 0.107 m along joint 7's axis.
# The default is Franka's "ready" pose.
name: panda
kind: spatial
angle_unit: rad
base_frame: panda_link0
tip_frame: panda_link8
joints:
  - name: panda_joint1
    link: panda_link1
    origin: {xyz: [0, 0, 0.333], rpy: [0, 0, 0]}
    axis: [0, 0, 1]
    lower: -2.8973
    upper: 2.8973
    velocity: 2.1750
    acceleration: 15
    default: 0.0
  - name: panda_joint2
    link: panda_link2
    origin: {xyz: [0, 0, 0], rpy: [-1.5707963267948966, 0, 0]}
    axis: [0, 0, 1]
    lower: -1.7628
    upper: 1.7628
    velocity: 2.1750
    acceleration: 7.5
    default: -0.7853981633974483
  - name: panda_joint3
    link: panda_link3
    origin: {xyz: [0, -0.316, 0], rpy: [1.5707963267948966, 0, 0]}
    axis: [0, 0, 1]
    lower: -2.8973
    upper: 2.8973
    velocity: 2.1750
    acceleration: 10
    default: 0.0
  - name: panda_joint4
    link: panda_link4
    origin: {xyz: [0.0825, 0, 0], rpy: [1.5707963267948966, 0, 0]}
    axis: [0, 0, 1]
    lower: -3.0718
    upper: -0.0698
    velocity: 2.1750
    acceleration: 12.5
    default: -2.356194490192345
  - name: panda_joint5
    link: panda_link5
    origin: {xyz: [-0.0825, 0.384, 0], rpy: [-1.5707963267948966, 0, 0]}
    axis: [0, 0, 1]
    lower: -2.8973
    upper: 2.8973
    velocity: 2.6100
    acceleration: 15
    default: 0.0
  - name: panda_joint6
    link: panda_link6
    origin: {xyz: [0, 0, 0], rpy: [1.5707963267948966, 0, 0]}
    axis: [0, 0, 1]
    lower: -0.0175
    upper: 3.7525
    velocity: 2.6100
    acceleration: 20
    default: 1.5707963267948966
  - name: panda_joint7
    link: panda_link7
    origin: {xyz: [0.088, 0, 0], rpy: [1.5707963267948966, 0, 0]}
    axis: [0, 0, 1]
    lower: -2.8973
    upper: 2.8973
    velocity: 2.6100
    acceleration: 20
    default: 0.7853981633974483
tip: {xyz: [0, 0, 0.107], rpy: [0, 0, 0]}
# Collision geometry: one capsule per link fitted to franka_description's collision meshes (example-robot-data
# 6.0.0) by scripts/fit_capsules.py; it encloses every mesh vertex.  Capsule/hull volume:
# link0 2.83, link1 2.79, link2 2.78, link3 2.25, link4 2.26, link5 2.74, link6 3.44, link7 2.34.
collision:
  capsules:
    - {link: panda_link0, a: [-0.052, -0.001, 0.055], b: [-0.031, -0.001, 0.065], radius: 0.121}
    - {link: panda_link1, a: [-0.001, -0.01, -0.114], b: [0, -0.074, -0.015], radius: 0.102}
    - {link: panda_link2, a: [0, -0.118, 0.01], b: [0, -0.011, 0.076], radius: 0.101}
    - {link: panda_link3, a: [0.002, 0.002, -0.057], b: [0.073, 0.057, -0.003], radius: 0.087}
    - {link: panda_link4, a: [-0.082, 0.06, 0.003], b: [-0.008, 0.002, 0.06], radius: 0.087}
    - {link: panda_link5, a: [-0.001, 0.009, -0.189], b: [0.001, 0.095, -0.004], radius: 0.095}
    - {link: panda_link6, a: [0.042, 0.016, 0.012], b: [0.077, 0.028, 0.004], radius: 0.097}
    - {link: panda_link7, a: [0, -0.001, 0.082], b: [0.029, 0.029, 0.083], radius: 0.054}
  # Pairs never checked (`collision_matrix panda.yaml`, 10000 samples; adjacent links never are):
  disabled:
    - [panda_link0, panda_link2]  # never nearer than 37 mm in 10000 samples
    - [panda_link0, panda_link3]  # never nearer than 65 mm in 10000 samples
    - [panda_link1, panda_link3]  # never nearer than 68 mm in 10000 samples
    - [panda_link1, panda_link4]  # never nearer than 71 mm in 10000 samples
    - [panda_link2, panda_link4]  # never nearer than 22 mm in 10000 samples
    - [panda_link3, panda_link5]  # never nearer than 27 mm in 10000 samples
    - [panda_link3, panda_link6]  # never nearer than 147 mm in 10000 samples
    - [panda_link3, panda_link7]  # never nearer than 128 mm in 10000 samples
    - [panda_link4, panda_link6]  # never nearer than 121 mm in 10000 samples
    - [panda_link4, panda_link7]  # never nearer than 104 mm in 10000 samples
    - [panda_link5, panda_link7]  # always within 8 mm in 10000 samples
