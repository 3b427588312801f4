<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>auv_bag</name>
  <version>0.1.0</version>
  <description>rosbag2 MCAP recording and bag tools of the AUV adaptive tracking project: the
    recorder node (every topic, with the nodes' parameters and what was lost), and auv-bag
    (info, analyze with figures, play, repair). Imports auv_common only; packages above it
    add subcommands through entry points.</description>
  <maintainer email="maintainers@auv-adaptive-control.invalid">AUV adaptive control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>auv_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosidl_runtime_py</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- the bag writer and reader use the pip package mcap (with zstandard and lz4). rosdep
       has no key for mcap itself; mcap-ros2-support (pip, upstream key since 2023)
       requires it, so this key installs both. -->
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- optional at run time: the figures of auv-bag analyze are drawn with it; without it
       the tools print the numbers and how to install it -->
  <test_depend>python3-matplotlib</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
