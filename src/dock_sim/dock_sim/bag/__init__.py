"""rosbag2 bag writing without rclpy: splits, metadata and the recorder's QoS form."""
