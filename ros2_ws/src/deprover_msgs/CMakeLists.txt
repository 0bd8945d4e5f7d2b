cmake_minimum_required(VERSION 3.16)
project(deprover_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/BodyState2D.msg"
  "msg/RoverState.msg"
  "msg/AttitudeEstimate.msg"
  "msg/ControllerState.msg"
  "msg/DeploymentCommand.msg"
  "msg/MotorPwm.msg"
  "msg/SunSensor.msg"
  "msg/ContactSwitches.msg"
  "msg/Event.msg"
  "srv/Command.srv"
  "action/Hop.action"
  DEPENDENCIES builtin_interfaces std_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
