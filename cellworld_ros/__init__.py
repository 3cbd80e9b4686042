"""cellworld_ros: a conservative 3D falling-sand world served over ROS 2.

The automaton lives in :mod:`cellworld_ros.core` (no rclpy, no open3d); the ROS node in
:mod:`cellworld_ros.ros`; its Python client in :mod:`cellworld_ros.client`; the
``cellworld`` command in :mod:`cellworld_ros.cli`; the benchmarks in :mod:`cellworld_ros.tools`.
"""

__version__ = "0.1.0"
