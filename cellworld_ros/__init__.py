"""cellworld_ros: a conservative 3D falling-sand world served over ROS 2.

The automaton lives in :mod:`cellworld_ros.core` (no rclpy, no open3d); the ROS node in
:mod:`cellworld_ros.ros`; command-line tools in :mod:`cellworld_ros.tools`.
"""

__version__ = "0.1.0"
