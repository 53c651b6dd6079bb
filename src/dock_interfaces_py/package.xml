<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dock_interfaces_py</name>
  <version>0.1.0</version>
  <description>The dock_sim graph contract in pure Python: topic, service and frame names, parameter specs and QoS profiles.</description>
  <maintainer email="dock-sim@example.com">dock_sim developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
