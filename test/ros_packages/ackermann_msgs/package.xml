<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ackermann_msgs</name>
  <version>2.0.2</version>
  <description>
    TEST-ONLY messages-only build of ackermann_msgs for vehicle_sim's tests (msg/ copied from
    ros-drivers/ackermann_msgs, branch ros2; see README.md here). Not the real package.
  </description>
  <maintainer email="vehicle_sim@example.invalid">vehicle_sim tests</maintainer>
  <license>BSD</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
