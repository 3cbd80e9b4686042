"""Views of a world as plain arrays (no rclpy): point clouds, per-element voxel lists."""
