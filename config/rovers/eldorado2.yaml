# El-Dorado II (Tohoku SRL), the paper's four-wheeled rover, as a rover file (docs/rovers.md):
# the default rover of every node and tool (slipctl.core.rover.rover_file.default_rover).
# Its URDF, eldorado2.urdf here, is the one source of its model: l 0.25, d 0.22, h 0.20 m,
# 40 kg, the wheel and steering limits (test_rover_file checks them). The rocker joints
# carry an effort limit in that URDF, so they are named passive here; the differential
# couples them (body pitch = their mean).
rover:
  name: ElDoradoII
  urdf: eldorado2.urdf
  wheel: ElDoradoII                               # config/wheels.yaml (r 92 mm from the URDF)
  soil: lunar_regolith_sim_ishigami2007_fig7cal   # Ishigami's simulant, c3 calibrated to Fig. 7 (slipctl/experiments/studies/calibrate.py)
  passive_joints: [rocker_left_joint, rocker_right_joint]
  differential: [rocker_left_joint, rocker_right_joint]
