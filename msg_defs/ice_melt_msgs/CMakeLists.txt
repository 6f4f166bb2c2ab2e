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

ament_export_dependencies(rosidl_default_runtime)
ament_package()
