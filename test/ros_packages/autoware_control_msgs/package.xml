<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>autoware_control_msgs</name>
  <version>1.12.0</version>
  <description>
    TEST-ONLY messages-only build of autoware_control_msgs for vehicle_sim's tests (msg/ copied from
    autowarefoundation/autoware_msgs; see README.md here). Not the real package.
  </description>
  <maintainer email="vehicle_sim@example.invalid">vehicle_sim tests</maintainer>
  <license>Apache License 2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
