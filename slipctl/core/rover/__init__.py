"""The rover model: the rover file (one frozen model from a URDF), its wheel and soil
parameter records and their presets; El-Dorado II is the default rover file."""
