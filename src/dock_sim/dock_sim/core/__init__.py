"""The headless physics core: pybullet and numpy, no rclpy."""
