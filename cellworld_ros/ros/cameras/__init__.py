"""The node's cameras, without the node: settings from parameters (:mod:`.settings`), poses
from ``set_pose`` (:mod:`.poses`), when to render (:mod:`.schedule`) and the messages of a
frame (:mod:`.messages`). Rendering itself is :mod:`cellworld_ros.render` (no rclpy)."""
