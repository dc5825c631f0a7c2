# El-Dorado II (Space Robotics Lab, Tohoku University): the four-wheeled rover of the
# paper's Sec. IV-VI. SI units. `source` per value: "paper" = Ding, Gao, Deng, Liu,
# Slip-Ratio-Coordinated Control ...; "assumption" = ours, not published in the paper
# (chosen to be plausible for a ~40 kg, 0.5 m-class research rover; change freely).
#
# Frames (REP 103): base_link origin at the midpoint of the two rocker pivots, x forward,
# y left, z up. Wheel numbering follows Fig. 9 / Eq. 15: 1 front-left (+l, +d),
# 2 rear-left (-l, +d), 3 rear-right (-l, -d), 4 front-right (+l, -d). Joints 1, 2 are the
# left and right rockers (axis y), 3-6 the steering joints (axis z) of wheels 1-4, 7-10 the
# wheel joints (axis y).
rover:
  name: ElDoradoII
  wheel: ElDoradoII                         # key of config/wheels.yaml (r = 92 mm, 30 lugs of 10 mm: paper)
  soil: lunar_regolith_sim_ishigami2007_fig7cal  # key of config/soils.yaml (assumption: the paper does not name the simulation soil; Ishigami's simulant is the Tohoku lab's, its c3 calibrated to Fig. 7, see slipctl/experiments/studies/calibrate.py)
  geometry:
    l: 0.25        # m, half wheelbase: rocker pivot to steering axis along x (Eq. 15 D3). assumption
    d: 0.22        # m, half track: body centre to rocker pivot along y (Eq. 15 D1). assumption
    h: 0.20        # m, steering joint to wheel centre along -z (Eq. 15 D6). assumption
    body_com: [0.0, 0.0, 0.05]   # m, body centre of mass in base_link. assumption
  mass:
    body: 24.0     # kg, body with electronics. assumption
    rocker: 2.0    # kg, each rocker arm. assumption
    steering: 1.0  # kg, each steering bracket with motor. assumption
    wheel: 2.0     # kg, each wheel with hub motor. assumption (total 24 + 4 + 4 + 8 = 40 kg)
  body_size: [0.50, 0.30, 0.12]  # m, box used for the body's inertia and visual. assumption
  differential: true  # rockers coupled so the body pitch is their mean (q_left = -q_right about the body). assumption: needed for a statically determinate rocker rover
  rocker_limit: 0.5   # rad, +- rocker travel. assumption
  steering_limit: 1.2 # rad, +- steering travel. assumption
  actuators:
    t_max: 15.0        # N*m, wheel motor torque limit (Eq. 11 T_max). assumption
    omega_max: 3.0     # rad/s, wheel speed limit. assumption
    alpha_max: 10.0    # rad/s^2, wheel acceleration limit of the command mux. assumption
    gear_ratio_rpm_to_rad_s: 9.437e-4  # wheel rad/s per motor RPM (paper, Sec. IV)
  joints:
    wheel: [wheel_1_joint, wheel_2_joint, wheel_3_joint, wheel_4_joint]
    steering: [steering_1_joint, steering_2_joint, steering_3_joint, steering_4_joint]
    rocker: [rocker_left_joint, rocker_right_joint]
