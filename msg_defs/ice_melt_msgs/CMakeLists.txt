cmake_minimum_required(VERSION 3.16)
project(ice_melt_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/IceBody.msg"
  "msg/IceBodyArray.msg"
  "msg/HeatSource.msg"
  "msg/HeatSourceArray.msg"
  "msg/MeltStats.msg"
  "msg/ColliderState.msg"
  "msg/ColliderStateArray.msg"
  "srv/Step.srv"
  "srv/LoadScene.srv"
  "srv/TeleportCollider.srv"
  DEPENDENCIES std_msgs geometry_msgs
)

# The ROS 2 Jazzy wheels on PyPI ship *__rosidl_generator_pyExport.cmake files that name include
# directories of the machine they were built on (/opt/python/...); CMake's generate step rejects an
# imported target whose include directory does not exist. Drop only the directories that do not
# exist, so a normal Jazzy install (where they all exist) is untouched.
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_t IN LISTS _imported)
  get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_kept "")
    foreach(_d IN LISTS _dirs)
      if(_d MATCHES "^\\$<" OR EXISTS "${_d}")
        list(APPEND _kept "${_d}")
      endif()
    endforeach()
    set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
