"""dock_sim's graph contract: names, parameter specs and QoS, in plain Python."""
