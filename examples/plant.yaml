# A plant file: the QBall-X4 X-position subsystem (3.32) with Table 3.1 values, continuous.
#   x' = A x + B u, y = C x + D u; states [X (m), X' (m/s), theta (rad), theta' (rad/s),
#   v_theta (PWM)], input u_theta (PWM). C defaults to I, D to 0, Ts (s) to 0 (continuous).
# Used by: sdtk lqr|dlqr|lqe|dlqe|c2d|lqrd|compare --plant examples/plant.yaml
A: [[0, 1, 0,    0,    0],
    [0, 0, 9.81, 0,    0],
    [0, 0, 0,    1,    0],
    [0, 0, 0,    0,    1600],   # 2 Kf l / Iyy, rad/s^2 per PWM
    [0, 0, 0,    0,    -15]]    # -delta, 1/s
B: [[0], [0], [0], [0], [15]]   # delta
