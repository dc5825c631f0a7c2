# ROS params file for `ros2 run slipctl sim_bridge --ros-args --params-file config/sim_bridge.yaml`.
# Values are the defaults; each is documented by its descriptor (`ros2 param describe`)
# and in docs/sim_bridge.md. SI units. "read-only": fixed at start-up.
sim_bridge:
  ros__parameters:
    use_sim_time: false           # must stay false: the bridge IS the clock (it publishes /clock)

    # --- world (read-only)
    rover: ""                     # rover file (docs/rovers.md, config/rovers/); empty: El-Dorado II (config/rovers/eldorado2.yaml). Its joint names and command order are the rover file's
    terrain: flat                 # flat | slope_9 | slope_12 | bumped_unsymmetrical | random_rough | random_rough_long (config/terrains.yaml), optionally NAME?key=value&... (family parameters)
    soil_patches: ""              # regions on other soils: YAML list of {x_from [m], x_to [m] (optional), soil (config/soils.yaml preset or mapping)}; empty: the rover file's soil everywhere (docs/sim_bridge.md "Soil regions")
    seed: -1                      # random terrain + odometry-noise seed; -1: the terrain preset's seed, noise seed 0
    contact: terramechanics       # terramechanics | rigid (bare pybullet contact, for comparisons)
    physics_rate: 1000.0          # Hz, physics steps; a whole multiple of control_rate
    control_rate: 100.0           # Hz, publish / command periods (10 physics steps each)
    t_max: 15.0                   # N*m, wheel motor torque limit T_max (Eq. 11); El-Dorado II's (the wheel effort limit of config/rovers/eldorado2.urdf)
    start_x: 0.0                  # m, start position of base_link in odom
    start_y: 0.0                  # m
    start_yaw: 0.0                # rad, start heading

    # --- odometry error, emulating visual odometry (changeable at run time)
    odom_noise_linear: 0.0        # m/s, std of the Gaussian noise per axis on the /odom linear velocity (position drifts by its integral)
    odom_noise_angular: 0.0       # rad/s, std per axis on the /odom angular velocity

    # --- timing (changeable at run time)
    mode: lockstep                # lockstep: wait for each period's wheel command | realtime: wall-clock pacing
    rate_factor: 1.0              # realtime mode: wall-clock speed-up
    lockstep_timeout: 1.0         # s of WALL time: longest lockstep wait for a wheel command, then step on with the held one
    command_timeout: 0.5          # s of SIM time: the wheels stop when the last valid wheel command is older
    duration: 0.0                 # s of sim time to run, then exit 0; 0: until Ctrl-C

    # --- sim-only truth under /sim/ (the controller never subscribes to it)
    publish_truth: true
