# ROS params file for `ros2 run slipctl controller --ros-args --params-file config/controller.yaml`
# (and the nodes run alone). Values are the defaults, which the nodes' parameter specs
# define (test/test_param_sources.py keeps this file equal to them); docs/interfaces.md
# lists every parameter with its range and meaning. Units SI. The rover's geometry and
# joint names (read-only) default to El-Dorado II (config/rovers/eldorado2.yaml); a real rover sets them in
# a params file of its own, as it sets the plausibility bounds (max_*, docs/safety.md).
# Against the simulator add `-p use_sim_time:=true`. A node-specific entry here beats a
# plain `-p name:=value` on the command line (ROS 2's rule: the more specific key wins),
# so to change one of these from the command line use a second params file.
slip_estimator:
  ros__parameters:
    rover: ""                   # rover file (docs/rovers.md) or shipped name; empty: El-Dorado II (the joint lists and geometry below)
    filter_time_constant: 0.1   # s (0.3 for noisy visual odometry: docs/controller-core.md)
    min_speed: 0.01             # m/s
    sync_tolerance: 0.02        # s, joint sample nearest each odometry stamp, at most this far
    motion_type: odometry       # odometry | pose (motion capture) | twist (visual odometry): docs/bags.md
    pose_window: 0.1            # s, motion_type pose: causal least-squares window of the poses
    rate_window: 0.1            # s, position-only encoders: slope of the positions over this
    restart_gap: 0.25           # s, a longer pause between odometry stamps restarts the filter
    joint_history: 1.0          # s, joint samples kept; odometry this far ahead stops waiting for them
    clock_offset: 0.0           # s, the motion's clock minus the encoders' (bag slip's --clock-offset)
    clock_offset_window: 0.0    # s, > 0: estimate the clock offset live over this window (20 for motion capture on its own clock)
velocity_compensator:
  ros__parameters:
    enabled: true               # false = method M2 passthrough
    kp: 10.0                    # paper Sec. VI
    ki: 0.0
    kd: 2.0
    derivative_filter: 0.0      # s, extra low-pass on the derivative
    measurement_filter: 0.5     # s, each of two low-pass stages on v_m (docs/controller-core.md)
    v_min: -0.5                 # m/s
    v_max: 0.5                  # m/s
    ramp_rate: 0.5              # m/s^2, v_d rate limit of the reference (0: none); a start ramps from the measured speed
    filter_reference: true      # the P term compares v_d through the measurement filter (false: the law before issue 28)
    keep_curvature: false       # true: yaw rate x v_c / v_d, a turn keeps its radius under slip
    trigger: odom               # odom | cmd_vel
    input_timeout: 0.25         # s, /cmd_vel older than this: v_d = 0 (the stop rule's age)
    restart_gap: 0.25           # s, a longer pause between odometry stamps restarts the PID
inverse_kinematics:
  ros__parameters:
    steering_limit: 1.2         # rad
    compensate_slip_angle: false
    input_timeout: 0.25         # s, /cmd_vel older than this: v_d = 0 (the stop rule's age)
    max_odom_lag: 0.25          # s, a command stamped further past its odometry sample: no targets
    sync_tolerance: 0.25        # s, joint sample nearest the odometry stamp, at most this far
wheel_command_mux:
  ros__parameters:
    method: M3                  # M1 | M2 | M3 | SLIP_FF
    omega_max: 3.0              # rad/s
    alpha_max: 10.0             # rad/s^2
    steering_limit: 1.2         # rad
    keep_curvature: false       # true: at omega_max/alpha_max every wheel scaled alike (a skid-steer keeps its turn)
    stop_deceleration: 5.0      # rad/s^2: a standstill /cmd_vel winds the wheels down (faults: zeros at once)
    slip_min: -0.5              # Eq. 12 law
    slip_max: 0.6
    input_timeout: 0.25         # s: the watchdog stops the wheels after this (docs/safety.md)
    restart_gap: 0.25           # s, a longer pause between the targets' stamps restarts the ramps
soil_estimator:
  ros__parameters:
    # idle in the controller unless -p soil_estimation:=true (docs/soil.md); its slip filter as the slip estimator's
    filter_time_constant: 0.1   # s
    min_speed: 0.01             # m/s
    sync_tolerance: 0.02        # s
    rate_window: 0.1            # s
    restart_gap: 0.25           # s
path_follower:
  ros__parameters:
    speed: 0.1                  # m/s
    lookahead: 0.5              # m
    goal_tolerance: 0.05        # m
    yaw_rate_max: 0.5           # rad/s
    path_length: 5.0            # m
