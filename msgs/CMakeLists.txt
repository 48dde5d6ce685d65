cmake_minimum_required(VERSION 3.16)
project(siad_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TrajectoryState.msg"
  "msg/AeroCoefficients.msg"
  "msg/PitchState.msg"
  "msg/AirData.msg"
  "msg/DeployCommand.msg"
  "msg/VehicleEvent.msg"
  "msg/DeployLogicStatus.msg"
  "msg/StepAck.msg"
  "msg/RecorderStatus.msg"
  "msg/RunReset.msg"
  DEPENDENCIES builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
