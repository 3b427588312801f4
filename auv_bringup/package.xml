<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>auv_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the AUV adaptive tracking system: the launch files of the whole
    system (simulation and vehicle), the vehicle profiles, the runners auv-sim (offline,
    batch and DDS runs) and auv-vehicle, the operator CLI auv-ctl, auv-sweep (many offline
    runs on a Dask cluster) and the auv-bag
    subcommands that need the controller.</description>
  <maintainer email="maintainers@auv-adaptive-control.invalid">AUV adaptive control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>auv_common</exec_depend>
  <exec_depend>auv_trajectory</exec_depend>
  <exec_depend>auv_adaptive_control</exec_depend>
  <exec_depend>auv_sim_plant</exec_depend>
  <exec_depend>auv_bag</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- auv-sweep needs dask and distributed, which have no rosdep key: pip install them
       (requirements.txt pins them) -->

  <test_depend>geometry_msgs</test_depend>
  <test_depend>nav_msgs</test_depend>
  <test_depend>diagnostic_msgs</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- the figures of auv-sweep's report (optional at run time: the plots extra) -->
  <test_depend>python3-matplotlib</test_depend>
  <!-- the tests read bags with the pip package mcap, which this key installs -->
  <test_depend>mcap-ros2-support</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
