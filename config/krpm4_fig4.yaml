# The paper's 4-joint KRPM with the reach limit of Figure 4: joint 3 may not
# go below -100 deg (without avoidance the Figure 4 maneuver takes it to -106).
name: krpm4_fig4
kind: planar
angle_unit: deg
base_frame: base_link
tip_frame: hand
joints:
  - {name: joint1, length: 1.0, lower: -160, upper: 160, velocity: 90, acceleration: 900, default: 90}
  - {name: joint2, length: 1.0, lower: -160, upper: 160, velocity: 90, acceleration: 900, default: 0}
  - {name: joint3, length: 1.0, lower: -100, upper: 160, velocity: 90, acceleration: 900, default: -90}
  - {name: joint4, length: 1.0, lower: -160, upper: 160, velocity: 90, acceleration: 900, default: 0}
# Collision geometry: each link a capsule of radius 0.05 m from its joint to the next (the last to the hand),
# checked against obstacles only: a planar arm's links move in parallel planes and pass each other (Figure 6).
collision:
  link_radius: 0.05
  disabled: [[link1, link3], [link1, link4], [link2, link4]]
