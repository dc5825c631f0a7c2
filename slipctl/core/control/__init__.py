"""The control laws: slip estimation, the PID compensator (Fig. 8), the command laws
M1/M2/M3/Eq. 12, path following.
"""
