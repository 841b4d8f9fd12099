# rrl_node parameters: ros2 run krpm_ros rrl_node --ros-args --params-file config/rrl_node.yaml
# Units: rad, m, s (REP 103). Every parameter can be changed at run time
# (ros2 param set /rrl_node NAME VALUE) except arm_file, robot_description,
# robot_description_topic, base_link and tip_link; a bad value is refused with the reason.
# An integer is taken for a double (rate: 50), integers for a list of doubles.
rrl_node:
  ros__parameters:
    arm_file: krpm4.yaml          # arm data file; a bare name is looked up in share/krpm_ros/config
    robot_description: ""         # URDF string: when set, used instead of arm_file...
    robot_description_topic: false  # true: wait for the URDF on the robot_description topic (as
                                  # robot_state_publisher publishes it), used instead of both...
    base_link: base_link          # ...with the chain from base_link...
    tip_link: tool0               # ...to tip_link
    rate: 100.0                   # control loop, Hz (1..2000): a command per joint_states, at most this often
    status_rate: 10.0             # ~/status, Hz
    algorithm: graded             # none | tolerance | tolerance_release | graded (the paper's 0..3),
                                  # weighted_least_norm | clamp | gradient_projection (README: Weightings)
    abig: 100.0                   # ABIG, the weight at a reach limit (>= 1)
    tolerance: 0.17453292519943295  # zone near a limit for tolerance / tolerance_release / clamp, rad (10 deg)
    # fixed_weights: [1.0, 2.0, 1.0, 1.0]   # A for algorithm none (Figure 3); default all 1
    task_axes: ''                 # controlled task axes: x y z rx ry rz (planar x z pitch), position, orientation;
    #                              # '' all; the others are free and add redundancy
    posture_gain: 0.0             # null-space pull toward posture, 1/s near it, at most this rad/s (0: off)
    # posture: [0.0, 0.0, 0.0, 0.0]  # preferred joint angles, rad; default the arm file's start angles
    #                              # (also set live by ~/posture, a sensor_msgs/JointState)
    # posture_weights: [1.0, 1.0, 1.0, 1.0]  # how much each joint's posture matters, > 0
    manipulability_gain: 0.0      # null-space push away from singular configurations, rad/s (0: off)
    limit_distance_gain: 0.0      # null-space push away from the reach limits, rad/s (0: off)
    # velocity_limits: [1.57, 1.57, 1.57, 1.57]  # rad/s; default from the arm file
    # acceleration_limits: [15.7, 15.7, 15.7, 15.7]  # rad/s^2 (.inf: none); default from the arm file
    #                              # (a URDF has none: set them here); stops ramp down within them
    # jerk_limits: [.inf, .inf, .inf, .inf]  # rad/s^3 (.inf: none, the default); any finite: servo commands,
    #                              # stops and move_to plans follow ruckig's jerk-limited profiles
    max_linear_speed: 0.5         # hand, m/s
    max_angular_speed: 1.0        # hand, rad/s
    pose_gain: 2.0                # pose servoing, 1/s
    command_in_type: speed_units  # speed_units (m/s, rad/s) | unitless (joystick axes in [-1, 1], times the scales)
    scale_linear: 0.2             # unitless: m/s of a full twist linear component
    scale_rotational: 0.8         # unitless: rad/s of a full twist angular component
    scale_joint: 0.5              # unitless: rad/s of a full joint_jog velocity
    speed_override: 1.0           # live share of the commanded speed for twist, pose and jog (0 holds the arm)
    command_timeout: 0.25         # twist / pose commands older than this stop the arm, s
    latch_pose: false             # true: a pose_cmd is a goal servoed to until reached or replaced, no stream
    halt_messages: 4              # velocity interface: zero commands sent once the arm stops, then none
                                  # until it moves (as moveit_servo); 0: a command every period
    marker_rate: 10.0             # ~/markers (visualization_msgs/MarkerArray) per second; 0: none
    joint_state_timeout: 0.5      # joint_states older than this stop the arm, s
    nr_tolerance: 1.0e-9          # Newton-Raphson trim tolerance, m and rad
    nr_max_iterations: 50
    damping: 0.0                  # damped least squares lambda; 0 = the paper's RRL
    singular_condition: 1.0e+8    # cond(J A^-1 J^T) above which a step is singular
    hard_limits: true             # refuse to execute plans that pass a reach limit
    check_collisions: true        # the arm's capsules against each other and collision_object: slow down, halt
    self_collision_proximity_threshold: 0.02   # m: links closing on each other nearer than this slow down
    scene_collision_proximity_threshold: 0.1   # m: the arm closing on an obstacle nearer than this slows down
    collision_halt_distance: 0.01  # m: closing on a collision halts here
    collision_avoidance: redundancy  # redundancy (the null space steers clear, then slow_down) | slow_down
    fallback: joint_space         # straight line failed: joint_space (move to joint angles inside the limits) | none
    goal_position_tolerance: 1.0e-6     # execution done when the hand is this close, m
    goal_orientation_tolerance: 1.0e-6  # ... and this close in rotation, rad
    goal_stopped_velocity: 0.01   # ... and every commanded joint rate at most this, rad/s
    trajectory_goal_tolerance: 0.0001  # command_interface trajectory: each joint's goal tolerance sent with a plan, rad
    trajectory_speed_scale: 0.5   # share of the velocity limits a plan is timed at (it starts and stops within acceleration_limits)
    tracking_gain: 10.0           # joint feedback while executing, 1/s
    execution_timeout: 5.0        # time to settle after the plan's duration, s
    service_introspection: contents  # move_to events on ~/move_to/_service_event (for bags): off, metadata, contents
    command_interface: velocity   # (read only) velocity: velocity_controller/commands | position:
                                  # position_controller/commands | trajectory: joint_trajectory_controller/joint_trajectory
