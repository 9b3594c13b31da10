<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>racoon_mcc</name>
  <version>0.1.0</version>
  <description>RACOON mission control: operator console, tele-operation and the Rerun dashboard.</description>
  <maintainer email="racoon-dev@example.org">RACOON developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>racoon_msgs</exec_depend>
  <exec_depend>racoon_common</exec_depend>
  <exec_depend>racoon_dynamics</exec_depend>  <!-- the models the dashboard and the prediction draw and simulate -->
  <exec_depend>racoon_obdh</exec_depend>  <!-- the teleop argument format -->
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
