# TABLE II of the paper: the initial conditions of the two docking simulations.
#   ros2 run dock_sim scenario_node --ros-args --params-file config/scenarios.yaml
# Each scenario is a parameter group; its keys are physics-node parameters that the scenario
# node sets on every physics node (SetParametersAtomically) before starting them.
/**/scenario_node:
  ros__parameters:
    scenario_names: [table2_case1, table2_case2]
    table2_case1:             # relative velocity 400 mm/s, relative attitude 0
      relative_velocity: 0.4
      pitch_deg: 0.0
    table2_case2:             # relative velocity 400 mm/s, pitch 10 deg
      relative_velocity: 0.4
      pitch_deg: 10.0
