<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>smcspo</name>
  <version>0.1.0</version>
  <description>Sensorless reaction-force estimation for robot arms: sliding mode control with a sliding perturbation observer (SMCSPO), a controller node, a dual-arm simulator node and an offline tool, in Rust on ros2-client.</description>
  <maintainer email="maintainers@example.org">smcspo maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cargo</buildtool_depend>

  <!-- Message packages whose types the nodes publish and subscribe (serialised by ros2-client;
       no generated code is linked, but a ROS 2 graph needs them to introspect the topics). -->
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch_xml</exec_depend>

  <test_depend>rclpy</test_depend>
  <test_depend>rmw_fastrtps_cpp</test_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
