cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

# The PyPI wheels' exported Python targets name the include directory of the machine that
# built them (/opt/python/...), which does not exist here; point them at this interpreter's.
find_package(Python3 REQUIRED COMPONENTS Development)
foreach(_pkg geometry_msgs std_msgs builtin_interfaces service_msgs)
  set(_target ${_pkg}::${_pkg}__rosidl_generator_py)
  if(TARGET ${_target})
    get_target_property(_includes ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    list(FILTER _includes EXCLUDE REGEX "^/opt/python/")
    list(APPEND _includes ${Python3_INCLUDE_DIRS})
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_includes}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
