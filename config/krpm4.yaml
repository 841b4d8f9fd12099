# The paper's kinematically redundant planar manipulator (KRPM), Figure 1:
# four pitch joints with unit links; task X, Z, P in the X-Z plane of base_link,
# joint axes +Y.  Reach limits +-160 deg as in Figures 5 and 6.
# Acceleration 900 deg/s^2 (full speed in 0.1 s) is ours: the paper gives none.
name: krpm4
kind: planar
angle_unit: deg          # unit of lower, upper, default (deg), velocity (deg/s), acceleration (deg/s^2)
base_frame: base_link
tip_frame: hand
joints:
  - {name: joint1, length: 1.0, lower: -160, upper: 160, velocity: 90, acceleration: 900, default: 90}
  - {name: joint2, length: 1.0, lower: -160, upper: 160, velocity: 90, acceleration: 900, default: 0}
  - {name: joint3, length: 1.0, lower: -160, upper: 160, velocity: 90, acceleration: 900, default: -90}
  - {name: joint4, length: 1.0, lower: -160, upper: 160, velocity: 90, acceleration: 900, default: 0}
# Collision geometry: each link a capsule of radius 0.05 m from its joint to the next (the last to the hand),
# checked against obstacles only: a planar arm's links move in parallel planes and pass each other (Figure 6).
collision:
  link_radius: 0.05
  disabled: [[link1, link3], [link1, link4], [link2, link4]]
