<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>krpm_ros</name>
  <version>0.1.0</version>
  <description>
    Optimal (weighted pseudo-inverse) resolved rate control of kinematically
    redundant arms with joint reach-limit avoidance, a goal-move service,
    a mock arm, and mcap bag recording and replay.
  </description>
  <maintainer email="krpm@example.com">krpm_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>trajectory_msgs</depend>
  <depend>std_srvs</depend>
  <depend>visualization_msgs</depend>
  <depend>krpm_interfaces</depend>
  <depend>control_msgs</depend>
  <!-- imported directly by the nodes (parameter descriptors, stamps) -->
  <depend>rcl_interfaces</depend>
  <depend>builtin_interfaces</depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- ruckig (pip: ruckig) is imported only when jerk_limits are set -->
  <!-- trimesh (pip: trimesh; pycollada for .dae) is imported only when a URDF names a collision mesh -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
