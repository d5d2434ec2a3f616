# TEST-ONLY build of tf2_msgs, messages only (TFMessage, TF2Error; not the srv/action of the real
# package, ros2/geometry2 jazzy, whose interface files these are). PyPI has no tf2_msgs wheel, so
# test/helpers_tf2_msgs.py builds this against the ROS 2 Jazzy wheels in the venv (rosidl
# generators, type supports, geometry_msgs) for test/ros/test_tf_dds.py. It writes msg/*.msg from
# vehicle_sim/msg_definitions (the Jazzy definitions) before configuring. Not installed anywhere
# but the test's cache in the venv; a ROS install has the real tf2_msgs.
cmake_minimum_required(VERSION 3.21)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

# The PyPI wheels' exported *__rosidl_generator_py targets carry the include directories of the
# machine that built them (/opt/python/cp311-cp311/...), which do not exist here: point them at
# this interpreter's Python and NumPy headers, what they stand for.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
get_directory_property(_imported_targets IMPORTED_TARGETS)
foreach(_target IN LISTS _imported_targets)
  if(_target MATCHES "__rosidl_generator_py$")
    set_target_properties(${_target} PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

ament_package()
