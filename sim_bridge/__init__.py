"""The simulated rover (any rover of a rover file; El-Dorado II by default): pybullet
multibody + terramechanics contact."""
