"""dock_sim: the thermal-vacuum docking test platform, simulated on ROS 2 Jazzy."""
