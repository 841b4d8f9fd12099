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
