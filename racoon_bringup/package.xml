<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>racoon_bringup</name>
  <version>0.1.0</version>
  <description>RACOON lab bringup, configuration, introspection tools, bag record and replay.</description>
  <maintainer email="racoon-dev@example.org">RACOON developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>racoon_msgs</exec_depend>
  <exec_depend>racoon_common</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rosbags</exec_depend>  <!-- pip: the bag writer (no rosbag2 on PyPI) -->
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>racoon_dynamics</exec_depend>
  <exec_depend>racoon_obdh</exec_depend>
  <exec_depend>racoon_relay</exec_depend>
  <exec_depend>racoon_mcc</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
