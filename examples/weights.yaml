# An LQR weights file for the 5-state X subsystem (examples/plant.yaml): Q (n x n), R (m x m),
# optional N (n x m cross weight). J = int x'Q x + u'R u + 2 x'N u dt. Here Bryson-like:
# X within 0.5 m, theta within 0.2 rad, u_theta within 0.25 PWM.
# Used by: sdtk lqr|dlqr|lqrd --weights examples/weights.yaml
Q: [[4, 0, 0,  0, 0],
    [0, 1, 0,  0, 0],
    [0, 0, 25, 0, 0],
    [0, 0, 0,  1, 0],
    [0, 0, 0,  0, 0.25]]
R: [[16]]
