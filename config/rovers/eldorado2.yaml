# El-Dorado II (Tohoku SRL), the paper's four-wheeled rover, as a rover file (docs/rovers.md).
# Its URDF is the simulator's (sim_bridge/urdf.py builds it from config/eldorado2.yaml:
# l 0.25, d 0.22, h 0.20 m, 40 kg); eldorado2.urdf here is a copy (test_rover_file checks
# they stay equal). The rocker joints carry an effort limit in that URDF, so they are
# named passive here; the differential couples them (body pitch = their mean).
rover:
  name: ElDoradoII
  urdf: eldorado2.urdf
  wheel: ElDoradoII                               # config/wheels.yaml (r 92 mm from the URDF)
  soil: lunar_regolith_sim_ishigami2007_fig7cal   # as config/eldorado2.yaml
  passive_joints: [rocker_left_joint, rocker_right_joint]
  differential: [rocker_left_joint, rocker_right_joint]
