"""The ROS 2 shell around the core: adapters, messages and the node."""
