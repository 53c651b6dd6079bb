"""The ROS 2 nodes: thin adapters between the graph and the headless core."""

from dock_sim import fastdds

# Each node's module is imported through this package before its main() calls rclpy.init, so
# a node started by hand (`ros2 run`, `python -m dock_sim.nodes.<node>`, the console scripts)
# gets dock_sim's Fast DDS profile too, unless FASTRTPS_DEFAULT_PROFILES_FILE is set already.
fastdds.use_packaged_profile()
