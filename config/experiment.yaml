# Parameters of the closed-loop experiment graph (`slipctl experiment ...`): loaded on top of
# config/sim_bridge.yaml and config/controller.yaml; what a run is (terrain, seed, method,
# v_d, path length) and its overrides come after it (slipctl/experiments/engine/graph_params.py).
# Same form as a ROS params file. Units SI.
sim_bridge:
  ros__parameters:
    # The bridge waits for each period's wheel command before stepping the physics:
    # runs are deterministic and as fast as the machine allows.
    mode: lockstep
    # s of wall time. On a loaded machine a process can wait over a second for a core;
    # a lockstep timeout then steps on with the held command and changes the run. Ten
    # seconds keeps runs deterministic under load (a graph that stopped answering is
    # still caught, and the engine's --run-timeout ends a run that never finishes).
    lockstep_timeout: 10.0
slip_estimator:
  ros__parameters:
    use_sim_time: true          # the bridge publishes /clock; it alone stays on wall time
velocity_compensator:
  ros__parameters:
    use_sim_time: true
    # Lockstep determinism: one PID step per new /cmd_vel makes each period a strict chain
    # /odom -> path_follower /cmd_vel -> compensator -> IK -> mux -> wheel command. With
    # controller.yaml's `trigger: odom` the compensator steps on /odom and may combine it
    # with the previous period's /cmd_vel, depending on which callback runs first.
    trigger: cmd_vel
inverse_kinematics:
  ros__parameters:
    use_sim_time: true
wheel_command_mux:
  ros__parameters:
    use_sim_time: true
path_follower:
  ros__parameters:
    use_sim_time: true
ratio_commander:                # the fixed-ratio wheel commander of the Fig. 7 runs
  ros__parameters:
    use_sim_time: true
recorder:
  ros__parameters:
    # What the metrics, the tables and the figures read from a run's bag, nothing more:
    # the driver and controller topics, the estimated and the true slips, the true work.
    # Each truth topic not recorded is not even published by the bridge (it publishes
    # only those with subscribers): the other seven cost ~10 % of a period. Add
    # /imu/data, /sim/sinkage, /sim/contact_normals, /sim/wheel_wrench/wheel_N ... here
    # to keep them.
    topics: [/clock, /joint_states, /odom, /cmd_vel, /cmd_vel_compensated,
             /inverse_kinematics/wheel_targets, /slip_estimator/slip,
             /slip_estimator/slip_angle, /wheel_velocity_controller/commands,
             /steering_position_controller/commands, /sim/slip, /sim/effective_work]
