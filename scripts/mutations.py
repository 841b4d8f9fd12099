"""Mutation checks: break one rule of the code at a time and run the test that guards it, which must fail.

    source env.sh && python scripts/mutations.py [NAME ...]     # all, or the ones named; exit 1 if one survives

Not part of the test suite (each mutation reruns a test, some of them with nodes: a few minutes in all).
Each mutation replaces one exact piece of one source file, runs its tests with pytest, and puts the file
back as it was, its modification time included.  A mutant kernel source compiles into a cache folder of its
own (krpm_ros.core.kernels: one per version of the kernels' sources), removed afterwards: the restored
sources find their cached kernels as they were.  The installed tree links to these sources (setup.sh builds
with --symlink-install), so the nodes that a test starts run the mutant too.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from krpm_ros.core.kernels import kernel_sources, sources_digest  # noqa: E402 (this checkout's, not installed)


WARM_UP = ('from krpm_ros.core.arm_file import find_arm_file, load_arm; from krpm_ros.core.warm_up import warm_up; '
           "warm_up(load_arm(find_arm_file('')))")


class Mutation(NamedTuple):
    name: str  # the rule broken
    path: str  # the source, relative to the repo
    old: str  # the exact text replaced (once in the file)
    new: str
    tests: tuple  # pytest node ids that must fail


MUTATIONS = [
    Mutation('the collision floor halts the arm on every path and command interface',
             'krpm_ros/core/collision_avoidance.py',
             '        if not rates.any():\n            return Step(rates)\n        near = self.check.near(state)',
             "        if state.settings.collision_avoidance != 'none':\n            return Step(rates)\n"
             '        near = self.check.near(state)',
             ('test/core/test_collision.py::test_every_path_and_command_interface_halts_before_the_table',)),
    Mutation("the controller's goal tolerance is trajectory_goal_tolerance", 'krpm_ros/nodes/plan_goals.py',
             "position=p['trajectory_goal_tolerance'],", "position=p['goal_stopped_velocity'],",
             ('test/nodes/test_trajectory_execution.py::'
              'test_the_goal_sent_to_the_controller_carries_the_readmes_tolerances',)),
    Mutation('~/pause aborts an executing move_to (on the trajectory interface: cancels the goal)',
             'krpm_ros/core/controller.py', "            self._finish(Code.ABORTED, 'paused')", '            pass',
             ('test/nodes/test_trajectory_execution.py::'
              'test_a_stop_or_a_pause_cancels_the_goal_and_the_arm_holds_where_it_is',)),
    Mutation('a velocity command preempts a running follow_joint_trajectory goal', 'krpm_ros/nodes/arm_node.py',
             "            self._preempt('a velocity command')", '            pass',
             ('test/nodes/test_follow_joint_trajectory.py::'
              'test_a_velocity_or_position_command_or_a_reset_preempts_the_running_goal',
              'test/nodes/test_trajectory_execution.py::'
              'test_a_topic_command_that_replaces_the_controllers_goal_fails_the_move_to_in_its_words')),
    Mutation('a move_to plan into an obstacle is refused IN_COLLISION', 'krpm_ros/core/goal_move.py',
             '    found = None if contact is None else contact(moved.positions)', '    found = None',
             ('test/nodes/test_collision_object.py::'
              'test_a_move_to_through_the_ball_is_refused_in_collision_naming_the_row_and_nothing_moves',)),
    Mutation('a move_to goal that fails is ABORTED', 'krpm_ros/nodes/move_to_action.py',
             '        else:\n            goal_handle.abort()', '        else:\n            goal_handle.succeed()',
             ('test/nodes/test_acceleration_action.py::test_a_goal_that_fails_is_aborted_with_the_code_and_words',)),
    Mutation("SLOW_LOOP below the README's 90% of rate", 'krpm_ros/core/controller.py',
             'SLOW_SHARE = 0.9  #', 'SLOW_SHARE = 0.88  #',
             ('test/core/test_controller.py::test_status_says_slow_loop_below_slow_share_of_rate',)),
    Mutation("BAD_INPUT for the README's last second", 'krpm_ros/core/controller.py',
             'BAD_INPUT_TIME = 1.0  #', 'BAD_INPUT_TIME = 0.9  #',
             ('test/core/test_controller.py::test_status_says_bad_input_for_a_second_after_a_refusal',)),
    Mutation("the singularity guard's time constant is the README's 0.2 s", 'krpm_ros/core/singularity.py',
             'HORIZON = 0.2  # s:', 'HORIZON = 0.3  # s:',
             ('test/nodes/test_singularity.py::'
              'test_the_approach_has_a_time_constant_of_0_2_s_and_ends_at_a_quarter_of_singular_condition',)),
    Mutation('the singularity guard stops at 1/4 of singular_condition', 'krpm_ros/core/singularity.py',
             'STOP_AT = 0.25\n', 'STOP_AT = 0.5\n',
             ('test/nodes/test_singularity.py::'
              'test_the_approach_has_a_time_constant_of_0_2_s_and_ends_at_a_quarter_of_singular_condition',)),
    Mutation("the mock arm's watchdog default is the README's 0.1 s", 'krpm_ros/core/parameters.py',
             "    Spec('command_timeout', float, 0.1,", "    Spec('command_timeout', float, 0.2,",
             ('test/core/test_parameters.py::test_every_default_the_readme_quotes_is_the_tables',
              'test/nodes/test_faults.py::'
              'test_the_mock_arms_default_watchdog_stops_it_a_tenth_of_a_second_after_the_last_command')),
    Mutation("the collision halt distance default is the README's 0.01 m", 'krpm_ros/core/parameters.py',
             "    Spec('collision_halt_distance', float, 0.01,", "    Spec('collision_halt_distance', float, 0.005,",
             ('test/core/test_parameters.py::test_every_default_the_readme_quotes_is_the_tables',)),
    Mutation('command_interface is read-only', 'krpm_ros/core/parameters.py',
             "choices=INTERFACES,\n         read_only=True),", "choices=INTERFACES,\n         read_only=False),",
             ('test/nodes/test_nodes.py::test_the_arm_and_its_command_interface_are_read_only_at_run_time',)),
    Mutation('joint_states are taken best effort (they hear every publisher)', 'krpm_ros/nodes/rrl_node.py',
             'reliability=qos_profile_sensor_data.reliability,',
             'reliability=qos_profile_services_default.reliability,',
             ('test/nodes/test_nodes.py::test_the_subscriptions_have_the_qos_the_readme_gives',)),
    Mutation('twist_cmd is reliable, depth 10', 'krpm_ros/nodes/rrl_node.py',
             "self.loop.subscribe(TwistStamped, '~/twist_cmd', 10)",
             "self.loop.subscribe(TwistStamped, '~/twist_cmd', qos_profile_sensor_data)",
             ('test/nodes/test_nodes.py::test_the_subscriptions_have_the_qos_the_readme_gives',)),
    Mutation("a URDF's collision mesh becomes the capsule that holds it", 'krpm_ros/core/arm_file.py',
             "        elif shape.tag == 'mesh':", "        elif shape.tag == 'no mesh':",
             ('test/core/test_meshes.py::test_the_makers_panda_urdf_and_meshes_give_the_shipped_capsules',)),
    Mutation("a mesh's capsule holds every vertex, not only those the fit's axis saw", 'krpm_ros/core/meshes.py',
             '        if excess <= -ENCLOSURE_TOLERANCE:', '        if True:',
             ('test/core/test_meshes.py::test_the_makers_panda_urdf_and_meshes_give_the_shipped_capsules',)),
    Mutation('a link fixed along the chain keeps its pose in the frame it rides', 'krpm_ros/core/arm_file.py',
             "            placed.append((joint.find('child').get('link'), len(names), pending))",
             "            placed.append((joint.find('child').get('link'), len(names), np.eye(4)))",
             ('test/core/test_meshes.py::test_links_fixed_along_the_chain_bring_their_geometry',)),
    Mutation('the nodes name each mesh that gave no geometry', 'krpm_ros/nodes/support.py',
             '        for reason in self.arm.unread_geometry:', '        for reason in ():',
             ('test/nodes/test_node_config.py::test_arm_from_the_robot_description_topic',)),
    Mutation('a move_to plan is checked for collisions between its rows', 'krpm_ros/core/collision.py',
             '        count = segment_configurations(a, b, resolution)', '        count = 1',
             ('test/core/test_collision.py::test_a_move_to_plan_through_an_obstacle_is_refused_in_collision',)),
    Mutation('the joint-space fallback checks its own path for collisions', 'krpm_ros/core/goal_move.py',
             '    if contact is not None and contact(path[0]) is not None:', '    if False:',
             ('test/core/test_collision.py::test_the_joint_space_fallback_goes_around_the_obstacle',)),
    Mutation('closing on a collision slows and halts the arm', 'krpm_ros/core/collision_avoidance.py',
             '        if scale >= 1.0:\n            return Step(rates)\n        pair = self.check.describe(',
             '        if True:\n            return Step(rates)\n        pair = self.check.describe(',
             ('test/core/test_collision.py::test_the_hand_driven_into_a_table_halts_before_it',
              'test/core/test_collision.py::test_self_collision_halts_the_panda_before_its_links_touch')),
    Mutation('the redundancy steers the arm clear of an obstacle', 'krpm_ros/core/collision_avoidance.py',
             '        if s.collision_avoidance != REDUNDANCY or not rates.any():',
             '        if True:',
             ('test/core/test_collision.py::test_the_redundancy_steers_the_elbow_clear_where_slowing_down_halts',)),
    Mutation('closing on a collision, the rates are scaled by the square root of the distance left',
             'krpm_ros/core/collision_avoidance.py', 'min(math.sqrt(room / (thresholds[a] - halt)),',
             'min(room / (thresholds[a] - halt),',
             ('test/core/test_collision.py::test_the_rates_are_scaled_by_the_square_root_of_the_distance_left',)),
    Mutation("mock_arm_node holds still once the last velocity command is command_timeout old",
             'krpm_ros/sim/kinematic.py', '(self.w if now - self.w_stamp <= timeout else self.still)', 'self.w',
             ('test/nodes/test_faults.py::'
              'test_the_mock_arms_default_watchdog_stops_it_a_tenth_of_a_second_after_the_last_command',)),
    Mutation('rrl_node sends halt_messages zero commands when it stops', 'krpm_ros/core/joint_commands.py',
             'return None if 0 < halt_messages < self.zeros else', 'return None if 0 < halt_messages else',
             ('test/nodes/test_faults.py::test_mock_arm_killed_mid_move_then_restarted',)),
    Mutation('marker_rate 0 publishes no markers', 'krpm_ros/nodes/rrl_node.py',
             'create_timer(1.0 / rate, self._publish_markers) if rate > 0 and self.markers_heard',
             'create_timer(1.0 / (rate or 10.0), self._publish_markers) if self.markers_heard',
             ('test/nodes/test_teleop_commands.py::'
              'test_marker_rate_0_publishes_no_markers_and_setting_it_back_resumes_them',)),
    Mutation('~/hand_pose comes each status period', 'krpm_ros/nodes/rrl_node.py',
             '        if hand is not None:  # stamped as the joint_states',
             '        if hand is not None and msg.header.stamp.nanosec % 2:  # stamped as the joint_states',
             ('test/nodes/test_node_interop.py::test_hand_pose_comes_each_status_period',)),
    Mutation("a simulated joint without an effort limit gets the README's 1000 N m", 'krpm_ros/sim/model.py',
             'DEFAULT_EFFORT_LIMIT = 1000.0', 'DEFAULT_EFFORT_LIMIT = 500.0',
             ('test/sim/test_simulator.py::test_an_arm_files_drives_saturate_at_1000_n_m_on_rotors_of_0_01_kg_m2',)),
    Mutation("every simulated joint has the README's rotor inertia 0.01 kg m^2", 'krpm_ros/sim/model.py',
             'ARMATURE = 0.01', 'ARMATURE = 0.02',
             ('test/sim/test_simulator.py::test_an_arm_files_drives_saturate_at_1000_n_m_on_rotors_of_0_01_kg_m2',)),
    Mutation('trajectory servoing points are stamped 0 (start on receipt)', 'krpm_ros/nodes/rrl_node.py',
             '            if command.values is not None:  # a servoing point: its rates\n',
             '            msg.header.stamp = self.get_clock().now().to_msg()\n'
             '            if command.values is not None:  # a servoing point: its rates\n',
             ('test/nodes/test_sim_arm.py::'
              'test_trajectory_servoing_sends_one_point_a_period_ahead_with_its_rates_stamped_0',)),
    Mutation('trajectory servoing points carry their rates', 'krpm_ros/nodes/rrl_node.py',
             'msg.points[-1].velocities = command.values.tolist()', 'pass',
             ('test/nodes/test_sim_arm.py::'
              'test_trajectory_servoing_sends_one_point_a_period_ahead_with_its_rates_stamped_0',)),
    Mutation("move_to's feedback gives the hand's rotation from the target", 'krpm_ros/nodes/move_to_action.py',
             'orientation_error=angular, code=int(code)', 'orientation_error=linear, code=int(code)',
             ('test/nodes/test_acceleration_action.py::'
              'test_the_feedback_gives_the_hands_distance_and_rotation_from_the_target_and_the_loops_code',)),
    Mutation("move_to's feedback gives the control loop's code", 'krpm_ros/nodes/move_to_action.py',
             'orientation_error=angular, code=int(code)', 'orientation_error=angular, code=int(code) + 1',
             ('test/nodes/test_acceleration_action.py::'
              'test_the_feedback_gives_the_hands_distance_and_rotation_from_the_target_and_the_loops_code',)),
    Mutation('follow_joint_trajectory feedback comes at 20 Hz by default', 'krpm_ros/core/parameters.py',
             "Spec('action_monitor_rate', float, 20.0,", "Spec('action_monitor_rate', float, 10.0,",
             ('test/nodes/test_follow_joint_trajectory.py::'
              'test_a_goal_is_followed_to_its_end_with_feedback_and_succeeds',)),
    Mutation('a move_to waits 2 s for the action server', 'krpm_ros/nodes/plan_goals.py',
             'SERVER_WAIT = 2.0', 'SERVER_WAIT = 6.0',
             ('test/nodes/test_trajectory_execution.py::'
              'test_without_the_action_server_a_move_to_fails_naming_the_action',)),
    Mutation("rrl_node's jog topic is its own ~/joint_jog (the README's remap finds it)", 'krpm_ros/nodes/rrl_node.py',
             "self.loop.subscribe(JointJog, '~/joint_jog', 10)", "self.loop.subscribe(JointJog, 'joint_jog', 10)",
             ('test/nodes/test_node_config.py::'
              'test_a_moveit_servo_jog_client_drives_rrl_node_through_the_readmes_remap',)),
    Mutation("plot_bag's markers.png shows six moments of the run", 'krpm_ros/demo/report.py',
             'MARKER_SNAPSHOTS = 6', 'MARKER_SNAPSHOTS = 3',
             ('test/demo/test_demo.py::test_figures_decode_to_drawn_images_of_their_size[markers.png]',)),
    Mutation('the trajectory topic drops what the action rejects', 'krpm_ros/nodes/arm_node.py',
             'if (problem := trajectory_refusal(self.arm.joint_names, trajectory, now, moving_end)) is not None:',
             'if (problem := None) is not None:',
             ('test/nodes/test_follow_joint_trajectory.py::'
              'test_a_trajectory_the_controller_would_not_take_is_dropped_from_the_topic_saying_why',)),
    Mutation('NO_JOINT_STATE counts the matched publishers of joint_states', 'krpm_ros/nodes/rrl_node.py',
             "f' ({sub.get_publisher_count()} publisher(s)", "f' ({0} publisher(s)",
             ('test/nodes/test_readme_claims_fed.py::test_no_joint_state_zero_velocity_then_nothing_and_no_plan',)),
    Mutation("the Panda's capsules are at most 3.4 times their meshes' hulls", 'config/panda.yaml',
             'b: [0.077, 0.028, 0.004], radius: 0.097}', 'b: [0.077, 0.028, 0.004], radius: 0.107}',
             ('test/core/test_meshes.py::test_the_panda_capsules_are_2_2_to_3_4_times_their_meshes_hulls',)),
    Mutation("a scene change checks an executing move_to's path ahead", 'krpm_ros/core/controller.py',
             '        if operation == ADD:  # a removed object can only free the path\n'
             '            self._check_execution_ahead()\n', '',
             ('test/core/test_collision.py::test_an_obstacle_put_on_an_executing_move_to_ends_it_in_collision_far_from_it',
              'test/nodes/test_trajectory_execution.py::'
              'test_an_obstacle_put_on_the_path_ahead_cancels_the_goal_and_the_arm_holds_far_from_it')),
    Mutation("the collision status gives the pair's distance as the judge measures it",
             'krpm_ros/core/collision_avoidance.py', "at {1e3 * near.distances[index]:.1f} mm'",
             "at {1e3 * near.distances[index] + 0.2:.1f} mm'",
             ('test/core/test_collision.py::test_the_hand_driven_into_a_table_halts_before_it',)),
    Mutation('the move_to action gives feedback at status_rate', 'krpm_ros/nodes/move_to_action.py',
             "timer = node.create_timer(1.0 / node.controller.parameters['status_rate'],",
             'timer = node.create_timer(1.0 / 10.0,',
             ('test/nodes/test_acceleration_action.py::test_the_feedback_comes_at_status_rate',)),
    Mutation('the tests and the demo discover on localhost only', 'krpm_ros/harness/processes.py',
             "    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'", '    pass',
             ('test/nodes/test_domains.py::test_the_tests_and_the_demo_discover_on_localhost_only',)),
    Mutation('robot_description is subscribed transient local, as robot_state_publisher publishes it',
             'krpm_ros/nodes/support.py', 'ROBOT_DESCRIPTION_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)',
             'ROBOT_DESCRIPTION_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.VOLATILE)',
             ('test/nodes/test_node_config.py::test_arm_from_the_robot_description_topic',)),
    Mutation('the objectives move a heavy joint less too (A^-1 z)', 'krpm_ros/core/rrl.py',
             '            arm, q, gains, posture, posture_weights)) / weights',
             '            arm, q, gains, posture, posture_weights))',
             ('test/core/test_objectives.py::'
              'test_with_graded_a_pull_takes_about_ten_times_the_gain_it_takes_with_none',)),
    Mutation("config/ur5.urdf's cylinders are fitted to ur_description's meshes", 'config/ur5.urdf',
             '<cylinder radius="0.075" length="0.036027767"/>', '<cylinder radius="0.07" length="0.036027767"/>',
             ('test/core/test_meshes.py::test_the_makers_ur5_and_xarm7_meshes_give_the_shipped_cylinders',)),
    Mutation('~/joint_command is published only while someone subscribes', 'krpm_ros/nodes/rrl_node.py',
             '            if self.joint_command_heard:\n', '            if True:\n',
             ('test/nodes/test_node_handlers.py::test_joint_command_is_published_only_while_someone_subscribes',)),
    Mutation('~/markers are drawn only while someone subscribes', 'krpm_ros/nodes/rrl_node.py',
             'if rate > 0 and self.markers_heard \\\n', 'if rate > 0 \\\n',
             ('test/nodes/test_node_handlers.py::test_markers_are_drawn_on_a_timer_only_while_someone_subscribes',)),
    Mutation("a URDF's always-touching pairs are found over the README's 1000 samples", 'krpm_ros/core/arm_file.py',
             'URDF_SAMPLES = 1000  #', 'URDF_SAMPLES = 500  #',
             ('test/core/test_collision.py::test_collision_matrix_samples_as_the_readme_says',)),
    Mutation("the move_to action's feedback carries the loop's code", 'krpm_ros/nodes/move_to_action.py',
             'orientation_error=angular, code=int(code)))', 'orientation_error=angular, code=0))',
             ('test/nodes/test_node_handlers.py::'
              'test_the_move_to_actions_feedback_carries_the_loops_progress_errors_and_code',)),
    Mutation('robot_description is subscribed only with robot_description_topic', 'krpm_ros/nodes/support.py',
             '        if self.arm is not None:\n            self.warn_unread_geometry()',
             '        if self.arm is not None:\n'
             "            self.create_subscription(String, 'robot_description', lambda msg: None, ROBOT_DESCRIPTION_QOS)\n"
             '            self.warn_unread_geometry()',
             ('test/nodes/test_nodes.py::test_robot_description_is_subscribed_only_with_robot_description_topic',)),
    Mutation("the study's moves are the paper's straight line of s = 80", 'krpm_ros/demo/study.py', 'STEPS = 80\n',
             'STEPS = 40\n', ('test/demo/test_study.py::test_the_study_commands_defaults_and_each_move_are_the_readmes',)),
    Mutation("the study's default is the README's 50 targets", 'krpm_ros/tools/study.py',
             "parser.add_argument('--targets', type=int, default=50,", "parser.add_argument('--targets', type=int, default=40,",
             ('test/demo/test_study.py::test_the_study_commands_defaults_and_each_move_are_the_readmes',)),
    Mutation("one warning per topic per the README's 2 s", 'krpm_ros/core/inputs.py', 'WARN_PERIOD = 2.0  #',
             'WARN_PERIOD = 1.5  #',
             ('test/core/test_controller.py::test_warnings_of_a_topic_are_throttled_to_one_per_warn_period',)),
    Mutation("a joint is drawn red at the paper's ABIG 100", 'krpm_ros/core/markers.py', 'WEIGHT_RED = 100.0  #',
             'WEIGHT_RED = 50.0  #',
             ('test/core/test_markers.py::test_a_joint_turns_from_green_to_red_by_its_weight_or_its_margin',)),
    Mutation("weighted_least_norm's weights are at most the README's 1e6", 'krpm_ros/core/weighting.py',
             'MAX_WEIGHT = 1e6\n', 'MAX_WEIGHT = 1e5\n',
             ('test/core/test_weighting.py::test_weighted_least_norm_weights_only_joints_moving_toward_a_limit',)),
    Mutation("the fallback tries the README's 4 postures and 40 via points", 'krpm_ros/core/goal_move.py',
             'CLEAR_GOALS, VIA_POINTS, VIA_SPREAD = 4, 40, 0.5', 'CLEAR_GOALS, VIA_POINTS, VIA_SPREAD = 4, 20, 0.5',
             ('test/core/test_collision.py::'
              'test_when_no_path_is_free_the_fallback_answers_in_collision_and_nothing_moves',)),
    Mutation('collision_object is taken with a history of 100 (a scene at once)', 'krpm_ros/nodes/rrl_node.py',
             'SCENE_QOS = 100 ', 'SCENE_QOS = 10 ',
             ('test/nodes/test_collision_object.py::test_a_scene_published_at_once_is_taken_whole',)),
    Mutation('~/joint_command comes every tick, also while the command topic is silent',
             'krpm_ros/nodes/rrl_node.py',
             '            if self.joint_command_heard:\n', '            if self.joint_command_heard and sent:\n',
             ('test/nodes/test_teleop_commands.py::'
              'test_joint_command_comes_every_tick_while_the_command_topic_is_silent',)),
    Mutation('motion that opens every near gap is not slowed', 'krpm_ros/core/collision_avoidance.py',
             '        if closing >= 0.0:\n            continue  # opening',
             '        if False:\n            continue  # opening',
             ('test/core/test_collision.py::test_motion_that_opens_the_gap_is_not_slowed',)),
    Mutation("a cylinder obstacle's half height is half its height", 'krpm_ros/core/collision.py',
             '        return np.array([0.5 * dims[0], dims[1], 0.0])',
             '        return np.array([dims[0], dims[1], 0.0])',
             ('test/core/test_collision.py::test_distances_agree_with_coal_to_a_micrometre',)),
    Mutation('the distance rates hold the closest points on their bodies', 'krpm_ros/core/collision.py',
             '                if frame >= j + 1:  # n . (z x (p - o))',
             '                if frame >= j + 1 and sign > 0.0:',
             ('test/core/test_collision.py::test_distance_rates_are_the_distances_derivative',)),
    Mutation('a collision object with a non-positive dimension is refused', 'krpm_ros/core/collision.py',
             '        if not all(np.isfinite(dims)) or min(dims) <= 0.0:', '        if not all(np.isfinite(dims)):',
             ('test/core/test_collision.py::test_a_bad_collision_object_is_refused_naming_it_and_nothing_changes',)),
    Mutation('on the trajectory interface a plan goes to the controller as a follow_joint_trajectory goal',
             'krpm_ros/nodes/rrl_node.py', '        if command.values is None and self.plan_goals is not None:',
             '        if False:',
             ('test/nodes/test_trajectory_execution.py::'
              'test_figure4_through_the_action_reaches_its_target_with_the_controllers_success',)),
    Mutation("a stopped move_to cancels its plan's goal", 'krpm_ros/nodes/rrl_node.py',
             '            self.plan_goals.cancel(execution)', '            pass',
             ('test/nodes/test_trajectory_execution.py::'
              'test_a_stop_or_a_pause_cancels_the_goal_and_the_arm_holds_where_it_is',)),
    Mutation('a followed goal is checked against its path tolerances while it runs',
             'krpm_ros/core/follow_trajectory.py',
             "            if violated(tol.path_position, error[0]).any() or violated(tol.path_velocity, error[1]).any():",
             '            if False:',
             ('test/nodes/test_follow_joint_trajectory.py::'
              'test_a_trajectory_into_a_hard_stop_violates_the_path_tolerance_and_the_arm_holds[mock_arm_node]',
              'test/core/test_follow_trajectory.py::test_a_path_violation_aborts_and_holds')),
    Mutation('a canceled or failed goal holds the arm where it is', 'krpm_ros/nodes/arm_node.py',
             '        if outcome.hold:', '        if False:',
             ('test/nodes/test_follow_joint_trajectory.py::test_a_cancel_holds_the_arm_where_it_is[sim_arm_node]',)),
    Mutation('a trajectory on the topic preempts the running goal', 'krpm_ros/nodes/arm_node.py',
             "        self._preempt('a trajectory on the topic')", '',
             ('test/nodes/test_follow_joint_trajectory.py::'
              'test_a_newer_goal_or_a_topic_trajectory_preempts_the_running_goal[mock_arm_node]',)),
    Mutation('outside the goal tolerances after goal_time aborts the goal', 'krpm_ros/core/follow_trajectory.py',
             '        if tol.goal_time > 0.0 and late > tol.goal_time:', '        if False:',
             ('test/core/test_follow_trajectory.py::'
              'test_outside_the_goal_tolerances_after_the_goal_time_aborts_and_without_one_waits',)),
    Mutation('a latched pose goal ends only once the arm has stopped at the target', 'krpm_ros/core/controller.py',
             "if latched and out.at_target and np.abs(self.pipeline.sent).max(initial=0.0) <= p['goal_stopped_velocity']:",
             'if latched and out.at_target:',
             ('test/core/test_teleop_decisions.py::'
              'test_a_latched_pose_goal_ends_only_once_the_arm_has_stopped_at_the_target',)),
    Mutation('a plan executed with jerk limits is tracked by its reference state, not a gain through the filter',
             'krpm_ros/core/pipeline.py', '        if state.execution is not None and state.q is not None:',
             '        if False:',
             ('test/core/test_jerk.py::test_a_plan_executed_at_full_speed_with_jerk_limits_arrives_within_them',)),
    Mutation('unitless twists and jogs are times their scales', 'krpm_ros/core/controller.py',
             "if not problem and p['command_in_type'] == 'unitless':", 'if False:',
             ('test/core/test_teleop_decisions.py::test_unitless_twists_and_jogs_are_times_their_scales',)),
    Mutation('the speed override scales a twist or a pose', 'krpm_ros/core/servo.py',
             '            v = s.speed_override * v', '            pass',
             ('test/core/test_teleop_decisions.py::test_the_speed_override_scales_twists_poses_and_jogs_live',)),
    Mutation("the objectives' motion is projected on the null space of J", 'krpm_ros/core/rrl.py',
             'rates = rates + fade * null_space_motion_kernel(J, weights, z)', 'rates = rates + fade * z',
             ('test/core/test_objectives.py::test_the_objectives_leave_the_hand_alone_and_improve[posture-none]',)),
    Mutation("the objectives move along A^-1 z, in eq. 7's metric, so each improves under any weights",
             'krpm_ros/core/rrl.py', '            arm, q, gains, posture, posture_weights)) / weights',
             '            arm, q, gains, posture, posture_weights))',
             ('test/core/test_objectives.py::test_the_objectives_leave_the_hand_alone_and_improve[posture-graded]',)),
    Mutation('the manipulability objective climbs its gradient', 'krpm_ros/core/objectives.py',
             'z += gains[MANIPULABILITY]', 'z -= gains[MANIPULABILITY]',
             ('test/core/test_objectives.py::test_the_objectives_leave_the_hand_alone_and_improve[manipulability-none]',)),
    Mutation('the null-space motion is cut to the share the braking bounds allow, not dropped',
             'krpm_ros/core/rrl.py',
             'rates = task_rates + largest_share(task_rates, null, lowest_rate, highest_rate) * null', 'rates = task_rates',
             ('test/core/test_objectives.py::test_a_posture_on_a_reach_limit_is_approached_and_the_limit_kept',)),
    Mutation('a pose held at its target goes on with the null-space objectives', 'krpm_ros/core/servo.py',
             'if at_target and not s.objectives.active:', 'if at_target:',
             ('test/core/test_objectives.py::'
              'test_a_held_hand_turns_the_arm_onto_the_preferred_posture[none-2.0-pose]',)),
    Mutation('the fallback searches again with A = I where the weights hold it off the solutions near a limit',
             'krpm_ros/core/goal_move.py', 'if q_goal is None and weighting != FixedWeights():', 'if False:',
             ('test/core/test_goal_move.py::'
              'test_the_fallback_finds_joint_angles_next_to_the_limits_that_the_weights_keep_it_from',)),
    Mutation("a jerk-limited ramp goes on from its profile's own acceleration", 'krpm_ros/core/pipeline.py',
             '            return self.made[1]\n', '            pass\n',
             ('test/core/test_jerk.py::test_a_twist_and_its_stop_keep_the_jerk_limit_and_the_line[0.0]',)),
    Mutation('a jerk-limited tick whose profile ruckig refuses takes the acceleration-only step',
             'krpm_ros/core/pipeline.py', '        if profile is None:\n            self.made = None',
             '        if jerks is None:\n            self.made = None',
             ('test/core/test_jerk.py::test_a_profile_ruckig_refuses_falls_back_to_the_acceleration_limit',)),
    Mutation('a late tick steps the jerk-limited profile by the time it took', 'krpm_ros/core/pipeline.py',
             '                                      jerks, state.elapsed)',
             '                                      jerks, state.dt)',
             ('test/core/test_jerk.py::test_a_twist_and_its_stop_keep_the_jerk_limit_and_the_line[0.3]',)),
    Mutation('move_to plans are timed with the jerk limits', 'krpm_ros/core/trajectory.py',
             'if jerk_limits is not None and np.isfinite(jerk_limits).any() and length > 0.0:',
             'if False:',
             ('test/core/test_jerk.py::test_a_joint_goal_is_timed_as_ruckigs_time_optimal_move',)),
    Mutation('servo commands are jerk-limited when jerk_limits are set', 'krpm_ros/core/pipeline.py',
             'profile = None if jerks is None else', 'profile = None if True else',
             ('test/nodes/test_acceleration_action.py::'
              'test_with_jerk_limits_a_twist_starts_from_rest_and_stops_in_small_steps[mock_arm_node]',)),
    Mutation('a joint faster than its braking bound brakes onto it within its acceleration limit',
             'krpm_ros/core/hard_limits.py', '        step = accelerations[i] * dt', '        step = np.inf',
             ('test/core/test_hard_limits.py::'
              'test_a_joint_faster_than_its_braking_bound_brakes_onto_it_within_its_acceleration_limit',)),
    Mutation('task_axes: the RRL solves only the rows of the axes controlled', 'krpm_ros/core/arm.py',
             "np.array(TASK_ROWS[self.kind])[self._task_index]", "np.array(TASK_ROWS[self.kind])",
             ('test/core/test_task_axes.py::test_task_axes_are_named_as_people_write_them',)),
    Mutation("an executed move_to ends when the hand is at the target in the plan's axes", 'krpm_ros/core/controller.py',
             'self.hand_errors(ex.target, ex.arm)', 'self.hand_errors(ex.target)',
             ('test/nodes/test_teleop_commands.py::'
              'test_a_position_only_move_to_reaches_the_position_and_leaves_the_orientation_free',)),
    Mutation('a joint goal leaves the joints it does not name where they are', 'krpm_ros/core/controller.py',
             "                                               q, 'joint_positions')",
             "                                               np.zeros(self.arm.n), 'joint_positions')",
             ('test/core/test_controller.py::test_a_joint_goal_is_planned_in_joint_space_the_joints_not_named_where_they_are',)),
    Mutation('a joint that eq. 8 would take past its reach limit leaves the solution, the others do the task',
             'krpm_ros/core/rrl.py', '    if within_bounds(scaled, lowest, highest):\n', '    if True:\n',
             ('test/core/test_hard_limits.py::test_the_other_joints_go_on_with_the_twist_while_one_is_held',)),
    Mutation('the last stage cuts what a lagging arm or a late tick would carry past a reach limit',
             'krpm_ros/core/pipeline.py', 'AccelerationLimit(), ReachLimit(arm),', 'AccelerationLimit(),',
             ('test/core/test_hard_limits.py::test_an_arm_that_runs_ahead_of_its_commands_is_never_commanded_past_a_limit',)),
    Mutation('a joint brakes within its acceleration limit to stop on its reach limit', 'krpm_ros/core/hard_limits.py',
             '    if not np.isfinite(acceleration):\n        return 0.5 * distance / period',
             '    if True:\n        return 0.5 * distance / period',
             ('test/core/test_hard_limits.py::test_a_jog_into_a_limit_brakes_and_stops_on_it',)),
    Mutation("the braking bound allows for a period of the drive's lag (late ticks, lagging drives)",
             'krpm_ros/core/hard_limits.py',
             '    k = np.floor(0.5 * (np.sqrt(9.0 + 8.0 * distance / (step * period)) - 3.0))\n'
             '    return (distance / period + 0.5 * step * k * (k + 1.0)) / (k + 2.0)',
             '    k = np.floor(0.5 * (np.sqrt(1.0 + 8.0 * distance / (step * period)) - 1.0))\n'
             '    return (distance / period + 0.5 * step * k * (k + 1.0)) / (k + 1.0)',
             ('test/core/test_hard_limits.py::test_a_jog_into_a_limit_brakes_and_stops_on_it[0.2]',)),
    Mutation('velocity scaling keeps rates within their limits', 'krpm_ros/core/hard_limits.py',
             '    if ratio <= 1.0:\n        return rates, 1.0\n    return rates / ratio, 1.0 / ratio',
             '    if ratio <= 2.0:\n        return rates, 1.0\n    return rates / ratio, 1.0 / ratio',
             ('test/core/test_properties.py::test_velocity_scaling_keeps_every_rate_within_its_limit_and_the_direction',)),
    Mutation("graded weighting (the paper's algorithm 3): 1 while moving toward mid-range", 'krpm_ros/core/weighting.py',
             '        if not direction[i] * offset < 0:\n            A[i] = 1.0 + (abig - 1.0)',
             '        if True:\n            A[i] = 1.0 + (abig - 1.0)',
             ('test/core/test_weighting.py',)),
    Mutation('bag_info exits 2 for a bag without metadata.yaml', 'krpm_ros/tools/bag_info.py',
             'EXIT_COMPLETE, EXIT_UNREADABLE, EXIT_PARTIAL = 0, 1, 2', 'EXIT_COMPLETE, EXIT_UNREADABLE, EXIT_PARTIAL = 0, 1, 0',
             ('test/bags/test_bag_interop.py::test_metadata_less_bags_are_not_complete',)),
    Mutation('rrl_node takes joint_states best effort (hears best-effort publishers)', 'krpm_ros/nodes/rrl_node.py',
             'reliability=qos_profile_sensor_data.reliability,',
             'reliability=qos_profile_services_default.reliability,',
             ('test/nodes/test_node_interop.py::test_a_default_subscriber_hears_the_mock_arm',)),
    Mutation("joint_states are judged by their age on arrival, not after waiting in the node's queue",
             'krpm_ros/core/inputs.py',
             'arrived = now - max(taken - reading.received, 0.0) if reading.received and taken else now',
             'arrived = now',
             ('test/core/test_controller.py::test_a_backlog_in_the_nodes_queue_never_makes_joint_states_stale',)),
    Mutation('a stamp older than the last joint_states is refused', 'krpm_ros/core/inputs.py',
             '    if stamp < latest:\n', '    if False:\n',
             ('test/core/test_controller.py::test_a_stamp_older_than_the_last_is_refused_while_the_last_is_fresh',)),
    Mutation('the shutdown log gives p50 and p99 in their places', 'krpm_ros/core/loop_statistics.py',
             '(p50, w50), (p99, w99), (top, wtop) = np.percentile', '(p99, w99), (p50, w50), (top, wtop) = np.percentile',
             ('test/core/test_controller.py::test_latency_report_counts_the_ticks_it_kept',)),
    Mutation('the launch file makes its nodes end with it', 'launch/krpm.launch.py',
             "SetEnvironmentVariable('KRPM_ROS_EXIT_WITH_PARENT', '1'),", '',
             ('test/nodes/test_launch_file.py::test_no_node_outlives_its_launch',)),
    Mutation('one process compiles the core while the others wait for its lock', 'krpm_ros/core/warm_up.py',
             '            exclusive = not cache_ready()\n            if exclusive:  # (flock',
             '            exclusive = not cache_ready()\n            if False:  # (flock',
             ('test/nodes/test_compile_at_start.py::test_concurrent_starts_compile_once_and_survive_sigint',)),
    Mutation('a plan-only action goal is served while a move_to of the service executes',
             'krpm_ros/nodes/move_to_action.py',
             'if self.goal_active or (goal.execute and node.controller.execution is not None):',
             'if self.goal_active or node.controller.execution is not None:',
             ('test/nodes/test_acceleration_action.py::'
              'test_while_the_service_executes_a_plan_only_goal_is_served_and_an_executing_one_rejected',)),
    Mutation("sim_arm_node's joint_states carry the drive torques", 'krpm_ros/sim/simulator.py',
             'self.data.qfrc_actuator.copy()', '0.0 * self.data.qfrc_actuator',
             ('test/nodes/test_sim_arm.py::test_joint_states_carry_efforts_at_500_hz_with_the_mock_arms_qos',)),
    Mutation("sim_arm_node publishes joint_states at 500 Hz by default", 'krpm_ros/core/parameters.py',
             "Spec('rate', float, 500.0, 'joint_states rate, Hz.'",
             "Spec('rate', float, 250.0, 'joint_states rate, Hz.'",
             ('test/nodes/test_sim_arm.py::test_joint_states_carry_efforts_at_500_hz_with_the_mock_arms_qos',)),
    Mutation('the loop schedule moves to joint_states a period or more apart', 'krpm_ros/core/schedule.py',
             'spaced = self.pending and not slept_through and', 'spaced = False and',
             ('test/core/test_schedule.py::'
              'test_joint_states_a_little_slower_than_rate_are_each_computed_at_once_and_no_tick_is_stale',)),
    Mutation('~/status keeps its grid after a stall (no quick one to catch up)', 'krpm_ros/core/schedule.py',
             'self.status_due += period * (1 + (now - self.status_due) // period)',
             'self.status_due = max(self.status_due + period, now)',
             ('test/core/test_schedule.py::test_after_a_stall_one_tick_and_status_keeps_its_grid',)),
    Mutation('~/stop drops the latched pose goal', 'krpm_ros/core/controller.py',
             "        was = self.executions.finish(Code.ABORTED, reason)\n        self.command = None\n        return was",
             "        was = self.executions.finish(Code.ABORTED, reason)\n        return was",
             ('test/core/test_teleop_decisions.py::test_stop_drops_a_latched_pose_goal',)),
    Mutation('rates not finite or over their limits become zero (the last line of defence)',
             'krpm_ros/core/pipeline.py',
             '        if within_limits(rates, state.settings.velocity_limits):',
             '        if True or within_limits(rates, state.settings.velocity_limits):',
             ('test/core/test_controller.py::test_rates_not_finite_or_over_their_limits_are_replaced_by_zero_and_said',)),
    Mutation('angles outside the reach limits or NaN are not sent (the last line of defence)',
             'krpm_ros/core/pipeline.py',
             '        if within_reach(angles, self.lower, self.upper):',
             '        if True or within_reach(angles, self.lower, self.upper):',
             ('test/core/test_controller.py::test_angles_outside_the_reach_limits_or_nan_are_not_sent_and_said',)),
    Mutation('a rate changes by at most acceleration_limits * dt, dt at most a period',
             'krpm_ros/core/pipeline.py',
             'return self.sent, min(elapsed, period), elapsed',
             'return self.sent, elapsed, elapsed',
             ('test/core/test_pipeline.py::test_acceleration_limit_ramps_from_rest_at_the_limit_direction_kept',)),
    Mutation("the servo's damping default is rrl_node's documented one", 'krpm_ros/core/servo.py',
             "damping: float = RRL_NODE['damping'].default", 'damping: float = 0.05',
             ('test/core/test_parameters.py::test_servo_settings_defaults_are_the_documented_ones',)),
    Mutation("speed_override's range is the README's 0..1", 'krpm_ros/core/parameters.py',
             "'move_to plans are timed by trajectory_speed_scale.', (0.0, 1.0)),",
             "'move_to plans are timed by trajectory_speed_scale.', (0.0, 2.0)),",
             ('test/core/test_parameters.py::test_every_range_the_readme_quotes_is_the_tables',)),
    Mutation('a joint goal or jog with a repeated joint name is refused, naming it', 'krpm_ros/core/inputs.py',
             '    if len(set(names)) != len(names):\n', '    if False:\n',
             ('test/core/test_controller.py::test_a_bad_joint_goal_is_refused_in_words',)),
    Mutation("JOINT_BOUND says the whole percentage of the command the others do (floored)", 'krpm_ros/core/servo.py',
             "f'the others do {np.floor(share * 100):.0f}% of the command'",
             "f'the others do {np.round(share * 100):.0f}% of the command'",
             ('test/core/test_hard_limits.py::test_joint_bound_says_what_share_of_the_command_the_others_do[0.001-the '
              'others do 41% of the command]',)),
    Mutation('JOINT_BOUND says "stopped: the command needs them" when the others can do none of it',
             'krpm_ros/core/servo.py', "if share > 0.0 else\n", "if share >= 0.0 else\n",
             ('test/core/test_hard_limits.py::test_joint_bound_says_what_share_of_the_command_the_others_do[0.0-'
              'stopped: the command needs them]',)),
    Mutation('JOINT_BOUND says "the others do all of the command" when they do', 'krpm_ros/core/servo.py',
             "'the others do all of the command' if share >= 1.0 else",
             "'the others do all of the command' if share >= 2.0 else",
             ('test/core/test_hard_limits.py::test_joint_bound_says_when_the_others_do_all_of_the_command',)),
    Mutation('only a pose is latched: a twist that replaces a latched pose goal goes stale',
             'krpm_ros/core/controller.py',
             "        latched = command.mode == Mode.POSE and p['latch_pose']", "        latched = p['latch_pose']",
             ('test/core/test_teleop_decisions.py::test_a_twist_replaces_a_latched_pose_goal',)),
    Mutation('move_to plans take none of the null-space objectives', 'krpm_ros/core/controller.py',
             '        weighting, code, message = request_weighting(p, steps, algorithm, abig, tolerance)',
             "        weighting, code, message = request_weighting(\n"
             "            p, steps, algorithm or ('gradient_projection' if p['posture_gain'] else ''), abig,\n"
             "            tolerance)",
             ('test/core/test_controller.py::test_a_move_to_plan_takes_none_of_the_null_space_objectives',)),
    Mutation("the joint-space fallback's via points are seeded", 'krpm_ros/core/goal_move.py',
             '    rng = np.random.default_rng(0)', '    rng = np.random.default_rng()',
             ('test/core/test_collision.py::'
              'test_the_fallbacks_via_points_are_seeded_the_same_request_plans_the_same_path',)),
    Mutation('while paused, twist and pose commands are ignored', 'krpm_ros/core/controller.py',
             "        if self.paused:\n            return self.refusals.throttled('pause',",
             "        if False:\n            return self.refusals.throttled('pause',",
             ('test/core/test_controller.py::'
              'test_a_pose_while_paused_is_ignored_and_not_servoed_to_after_the_resume',)),
    Mutation("a JointJog's header is not used (a stamped one is not dropped)", 'krpm_ros/nodes/conversions.py',
             'np.asarray(msg.velocities, dtype=float), np.asarray(msg.displacements',
             'np.asarray(msg.velocities, dtype=float) * (msg.header.stamp.sec == 0), np.asarray(msg.displacements',
             ('test/nodes/test_teleop_commands.py::test_a_joint_jog_moves_the_named_joint_and_the_others_hold',)),
    Mutation('a zero twist moves the arm onto the posture, the hand held', 'krpm_ros/core/servo.py',
             '        return self._resolve(q, clamp_parts(self.arm, v, s.max_linear_speed, s.max_angular_speed))',
             "        if not v.any():\n            return self.stop(q, Code.OK, 'zero twist')\n"
             '        return self._resolve(q, clamp_parts(self.arm, v, s.max_linear_speed, s.max_angular_speed))',
             ('test/core/test_objectives.py::'
              'test_a_held_hand_turns_the_arm_onto_the_preferred_posture[none-2.0-twist]',
              'test/core/test_objectives.py::'
              'test_a_held_hand_turns_the_arm_onto_the_preferred_posture[graded-20.0-twist]')),
    Mutation("collision_avoidance's default is redundancy", 'krpm_ros/core/parameters.py',
             "    Spec('collision_avoidance', str, REDUNDANCY,", "    Spec('collision_avoidance', str, 'slow_down',",
             ('test/core/test_collision.py::test_redundancy_is_the_default_collision_avoidance',)),
    Mutation("gradient projection's pull over a goal move is the README's -30 dH/dq", 'krpm_ros/core/weighting.py',
             'MOVE_GAIN = 30.0\n', 'MOVE_GAIN = 10.0\n',
             ('test/core/test_weighting.py::'
              'test_gradient_projection_pulls_30_dh_dq_over_a_goal_move_and_3_dh_dq_per_second_in_the_servo',)),
    Mutation("gradient projection's pull in the servo is the README's -3 dH/dq rad/s", 'krpm_ros/core/weighting.py',
             'RATE_GAIN = 3.0\n', 'RATE_GAIN = 1.0\n',
             ('test/core/test_weighting.py::'
              'test_gradient_projection_pulls_30_dh_dq_over_a_goal_move_and_3_dh_dq_per_second_in_the_servo',)),
    Mutation('the null-space objectives fade out toward a singular configuration', 'krpm_ros/core/rrl.py',
             '        fade = max(0.0, 1.0 - np.log(condition) / np.log(singular_condition))', '        fade = 1.0',
             ('test/core/test_objectives.py::test_the_objectives_fade_out_toward_a_singular_configuration',)),
    Mutation("the arm nodes stamp joint_states on the node's clock (sim time with use_sim_time)",
             'krpm_ros/nodes/arm_node.py', 'now_ns = self.clock_handle.get_now().nanoseconds  #',
             'now_ns = time.time_ns()  #',
             ('test/nodes/test_node_config.py::test_an_arm_node_on_sim_time_stamps_and_moves_by_the_clock',)),
    Mutation("the arms' motion (the simulated arm's physics) is locked to the node's clock", 'krpm_ros/nodes/arm_node.py',
             '                state = self.plant.advance(now)', '                state = self.plant.advance(time.time())',
             ('test/nodes/test_node_config.py::test_an_arm_node_on_sim_time_stamps_and_moves_by_the_clock',)),
    Mutation('acceleration_limits .inf lifts the ramps (the plan and the commands jump)', 'krpm_ros/core/servo.py',
             "acceleration_limits=np.array(values['acceleration_limits'], dtype=float),",
             "acceleration_limits=np.full(len(values['acceleration_limits']), 10.0),",
             ('test/nodes/test_sim_arm.py::test_a_plan_without_acceleration_limits_takes_the_drives_over_twice_the_torque',)),
    Mutation('a joint on its limit gets no rate toward it, not even rounding', 'krpm_ros/core/hard_limits.py',
             '        high = highest[i] + 1e-12 if highest[i] != 0.0 else 0.0', '        high = highest[i] + 1e-12',
             ('test/core/test_hard_limits.py::test_a_joint_on_its_limit_gets_no_rate_toward_it_not_even_rounding',)),
    Mutation('a singular stop ramps down within the acceleration limits', 'krpm_ros/core/controller.py',
             'STOP_AT_ONCE = (Code.NO_JOINT_STATE, Code.STALE_JOINT_STATE, Code.INVALID_REQUEST)',
             'STOP_AT_ONCE = (Code.NO_JOINT_STATE, Code.STALE_JOINT_STATE, Code.INVALID_REQUEST, Code.SINGULAR)',
             ('test/core/test_acceleration.py::test_a_singular_stop_ramps_down_within_the_limits_and_stays_stopped',)),
    Mutation("a singular stop keeps the joints' last directions (graded weights stay stopped)", 'krpm_ros/core/servo.py',
             "                                              f'> {s.singular_condition:.3g}; stopped', forget=False)",
             "                                              f'> {s.singular_condition:.3g}; stopped', forget=True)",
             ('test/core/test_acceleration.py::test_a_singular_stop_ramps_down_within_the_limits_and_stays_stopped',)),
    Mutation("a move_to names the controller's INVALID_GOAL (a topic command replaced its goal)",
             'krpm_ros/nodes/plan_goals.py', "('SUCCESSFUL', 'INVALID_GOAL', 'INVALID_JOINTS',",
             "('SUCCESSFUL', 'INVALID_JOINTS',",
             ('test/nodes/test_trajectory_execution.py::'
              'test_a_topic_command_that_replaces_the_controllers_goal_fails_the_move_to_in_its_words',)),
    Mutation("a mesh is read by its file's format (.stl .obj .ply .dae)", 'krpm_ros/core/meshes.py',
             "trimesh.load(str(path), force='mesh')", "trimesh.load(str(path), force='mesh', file_type='stl')",
             ('test/core/test_meshes.py::test_each_format_makers_ship_is_read_as_assimp_reads_it',)),
    Mutation('no parameter turns the hard limits off (here: jerk limits skip the last stage)', 'krpm_ros/core/pipeline.py',
             '        if state.q is None:\n            return Step(rates)\n        arm, limits = self.arm',
             '        if state.q is None or state.settings.jerk_limits is not None:\n            return Step(rates)\n'
             '        arm, limits = self.arm',
             ('test/core/test_hard_limits.py::test_no_other_parameter_turns_the_hard_limits_off',)),
    Mutation("the tests' ROS client makes an action client on its spin thread (rclpy#1589)",
             'krpm_ros/harness/processes.py',
             '        done = Future()\n        self._on_spin_thread.put((lambda: ActionClient(self.node, action_type, name), '
             'done))\n        client = done.result(timeout=30.0)',
             '        client = ActionClient(self.node, action_type, name)',
             ('test/nodes/test_ros_client.py::test_an_action_client_is_made_on_the_spin_thread',)),
    Mutation("an arm node's trajectory feedback is sent once per step of its loop", 'krpm_ros/nodes/trajectory_action.py',
             'if feedback is None or not goal_handle.is_active or feedback.stamp == last_stamp:',
             'if feedback is None or not goal_handle.is_active:',
             ('test/nodes/test_node_handlers.py::'
              'test_the_arm_nodes_trajectory_feedback_is_sent_once_for_each_step_of_the_loop',)),
    Mutation("the core refuses a number outside its parameter's range", 'krpm_ros/core/parameters.py',
             'spec.type in (int, float) and not spec.range[0] <= value <= spec.range[1]:',
             'spec.type in (int, float) and False:',
             ('test/core/test_controller.py::'
              'test_a_core_user_setting_speed_override_over_one_is_refused_and_nothing_changes',)),
]


def named(test, classname, name):
    """Whether a JUnit test case (its classname, name) is the pytest node id `test`, one of its parameter sets, or
    (`test` a file) one of its tests."""
    path, _, function = test.partition('::')
    return (classname == path.removesuffix('.py').replace('/', '.')
            and (not function or name == function or '[' not in function and name.startswith(function + '[')))


def run(mutation):
    """Apply the mutation, run its tests, restore the file and remove the mutant's kernel cache; (killed, seconds)."""
    path = ROOT / mutation.path
    text, stat = path.read_text(), path.stat()
    if text.count(mutation.old) != 1:
        raise SystemExit(f'{mutation.name}: the text to replace is not once in {mutation.path} (the code changed: '
                         'update scripts/mutations.py)')
    start, original = time.monotonic(), sources_digest()
    with tempfile.TemporaryDirectory() as folder:
        report = Path(folder) / 'report.xml'
        try:
            path.write_text(text.replace(mutation.old, mutation.new))
            mutant = sources_digest()
            if mutant != original and any(test.startswith(('test/nodes/', 'test/demo/')) for test in mutation.tests):
                # Nodes would compile the mutant core at start, past the tests' wait for them: compile it first
                # (warm_up itself, not its command, which removes the other versions' caches: the original's too)
                subprocess.run([sys.executable, '-c', WARM_UP], cwd=ROOT, capture_output=True)
            subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                            f'--junitxml={report}', *mutation.tests], cwd=ROOT, capture_output=True, text=True)
        finally:
            path.write_text(text)
            os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))
        # Killed: each test named failed (one case of it, if parametrized).  An error (a fixture's set-up or
        # teardown, e.g. a module fixture's check over the tests it served) is not the test saying the rule broke.
        failed = set() if not report.exists() else {
            (case.get('classname'), case.get('name')) for case in ET.parse(report).getroot().iter('testcase')
            if case.find('failure') is not None}
        killed = all(any(named(test, *case) for case in failed) for test in mutation.tests)
    if mutant != original:  # a kernel source: the mutant's kernels went to a cache folder of their own
        for folder in {path.parent for path in kernel_sources()}:
            shutil.rmtree(folder / '__pycache__' / f'kernels-{mutant}', ignore_errors=True)
    return killed, time.monotonic() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('names', nargs='*', help='words of the mutations to run (default: all)')
    chosen = [m for m in MUTATIONS if not parser.parse_args().names or
              any(word in m.name for word in parser.parse_args().names)]
    rows = []
    for mutation in chosen:
        print(f'[mutations] {mutation.name} ...', file=sys.stderr, flush=True)
        killed, seconds = run(mutation)
        rows.append((mutation.name, ' '.join(mutation.tests), 'failed (killed)' if killed else 'PASSED (survived)',
                     seconds))
    print('| mutation | test | result |\n|---|---|---|')
    for name, tests, result, seconds in rows:
        print(f'| {name} | `{tests}` | {result}, {seconds:.0f} s |')
    return 0 if all(row[2].startswith('failed') for row in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
