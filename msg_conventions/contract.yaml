# The machine-readable interface contract of the cellworld node (default name, no remapping).
# test/ros/test_contract.py holds the live node's graph, as another process sees it, to this.
# QoS: reliability and durability as DDS discovery reports them (depth is not discoverable).
node: /cellworld
publishes:
  - {name: /cellworld/world_info, type: std_msgs/msg/String, reliability: reliable, durability: transient_local, depth: 1}
  - {name: /cellworld/points, type: sensor_msgs/msg/PointCloud2, reliability: reliable, durability: transient_local, depth: 1}
  - {name: /cellworld/markers, type: visualization_msgs/msg/MarkerArray, reliability: reliable, durability: transient_local, depth: 1}
  - {name: /cellworld/edits, type: rcl_interfaces/msg/ParameterEvent, reliability: reliable, durability: transient_local, depth: 1000}
  - {name: /clock, type: rosgraph_msgs/msg/Clock, reliability: reliable, durability: transient_local, depth: 1}
  - {name: /diagnostics, type: diagnostic_msgs/msg/DiagnosticArray, reliability: reliable, durability: volatile, depth: 10}
  # the default camera, main (cameras.md); each camera <name> has the same seven topics
  - {name: /cellworld/camera/main/image_raw, type: sensor_msgs/msg/Image, reliability: reliable, durability: transient_local, depth: 1}
  - {name: /cellworld/camera/main/depth/image_raw, type: sensor_msgs/msg/Image, reliability: reliable, durability: transient_local, depth: 1}
  - {name: /cellworld/camera/main/labels/image_raw, type: sensor_msgs/msg/Image, reliability: reliable, durability: transient_local, depth: 1}
  - {name: /cellworld/camera/main/camera_info, type: sensor_msgs/msg/CameraInfo, reliability: reliable, durability: transient_local, depth: 1}
  - {name: /cellworld/camera/main/depth/camera_info, type: sensor_msgs/msg/CameraInfo, reliability: reliable, durability: transient_local, depth: 1}
  - {name: /cellworld/camera/main/labels/camera_info, type: sensor_msgs/msg/CameraInfo, reliability: reliable, durability: transient_local, depth: 1}
  - {name: /cellworld/camera/main/pose, type: geometry_msgs/msg/PoseStamped, reliability: reliable, durability: transient_local, depth: 1}
  # an agent, scout (agents.md); each agent <n> has the same two topics
  - {name: /cellworld/agents/scout/odom, type: nav_msgs/msg/Odometry, reliability: reliable, durability: volatile, depth: 10}
  - {name: /cellworld/agents/scout/state, type: std_msgs/msg/String, reliability: reliable, durability: transient_local, depth: 1}
# Only where the module named can be imported (a full ROS install; the PyPI wheels have no
# tf2_msgs): each agent's frame on /tf as tf2's broadcaster sends it (agents.md).
publishes_where_importable:
  - {name: /tf, type: tf2_msgs/msg/TFMessage, reliability: reliable, durability: volatile, depth: 100, module: tf2_msgs}
subscribes:
  - {name: /cellworld/camera/main/set_pose, type: geometry_msgs/msg/PoseStamped}
  - {name: /cellworld/agents/scout/cmd_vel, type: geometry_msgs/msg/Twist}
# Every node has these; listed so that the graph comparison is complete.
standard_publishes:
  - {name: /parameter_events, type: rcl_interfaces/msg/ParameterEvent}
  - {name: /rosout, type: rcl_interfaces/msg/Log}
services:
  - {name: /cellworld/spawn, type: rcl_interfaces/srv/SetParametersAtomically}
  - {name: /cellworld/remove, type: rcl_interfaces/srv/SetParametersAtomically}
  - {name: /cellworld/clear, type: std_srvs/srv/Trigger}
  - {name: /cellworld/reset_simulation, type: std_srvs/srv/Trigger}
  - {name: /cellworld/set_paused, type: std_srvs/srv/SetBool}
  - {name: /cellworld/step_simulation, type: rcl_interfaces/srv/SetParametersAtomically}
  - {name: /cellworld/save_world, type: rcl_interfaces/srv/SetParametersAtomically}
  - {name: /cellworld/load_world, type: rcl_interfaces/srv/SetParametersAtomically}
  - {name: /cellworld/list_worlds, type: std_srvs/srv/Trigger}
  - {name: /cellworld/spawn_agent, type: rcl_interfaces/srv/SetParametersAtomically}
  - {name: /cellworld/remove_agent, type: rcl_interfaces/srv/SetParametersAtomically}
  - {name: /cellworld/agents/scout/dig, type: rcl_interfaces/srv/SetParametersAtomically}
  - {name: /cellworld/agents/scout/place, type: rcl_interfaces/srv/SetParametersAtomically}
standard_services:
  - {name: /cellworld/describe_parameters, type: rcl_interfaces/srv/DescribeParameters}
  - {name: /cellworld/get_parameter_types, type: rcl_interfaces/srv/GetParameterTypes}
  - {name: /cellworld/get_parameters, type: rcl_interfaces/srv/GetParameters}
  - {name: /cellworld/get_type_description, type: type_description_interfaces/srv/GetTypeDescription}
  - {name: /cellworld/list_parameters, type: rcl_interfaces/srv/ListParameters}
  - {name: /cellworld/set_parameters, type: rcl_interfaces/srv/SetParameters}
  - {name: /cellworld/set_parameters_atomically, type: rcl_interfaces/srv/SetParametersAtomically}
# cellworld record (cellworld_ros/cli) reads the depths above: discovery does not report them.
