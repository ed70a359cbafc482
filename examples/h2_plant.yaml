# A generalized plant file: the thesis H2 problem (5.81)-(5.83) on the X subsystem, continuous.
#   x' = A x + B1 w + B2 u,  z = C1 x + D11 w + D12 u,  y = C2 x + D21 w + D22 u
# state [X, X', theta, theta', v_theta, x_w1 (wind filter)], w = [w1 (wind); w2 (5 sensor
# noises)], u = u_theta, z = [X; U2 u], y = the measured X and theta (rows of zeros for the
# unmeasured states) plus W2 w2. D11 and D22 default to 0.
# Used by: sdtk h2|compare --plant examples/h2_plant.yaml, sdtk h2norm --plant ... --controller ...
A: [[0, 1, 0,    0, 0,    0],
    [0, 0, 9.81, 0, 0,    0.0198],  # W1: wind enters X'' ...
    [0, 0, 0,    1, 0,    0],
    [0, 0, 0,    0, 1600, 0.011],   # ... and theta''
    [0, 0, 0,    0, -15,  0],
    [0, 0, 0,    0, 0,    -0.2]]    # wind filter A_w1
B1: [[0,   0, 0, 0, 0, 0],
     [0,   0, 0, 0, 0, 0],
     [0,   0, 0, 0, 0, 0],
     [0,   0, 0, 0, 0, 0],
     [0,   0, 0, 0, 0, 0],
     [0.6, 0, 0, 0, 0, 0]]          # B_w1
B2: [[0], [0], [0], [0], [15], [0]]
C1: [[1, 0, 0, 0, 0, 0],
     [0, 0, 0, 0, 0, 0]]
D12: [[0], [0.01]]                  # U2
C2: [[1, 0, 0, 0, 0, 0],
     [0, 0, 0, 0, 0, 0],
     [0, 0, 1, 0, 0, 0],
     [0, 0, 0, 0, 0, 0],
     [0, 0, 0, 0, 0, 0]]
D21: [[0, 0.01, 0,    0,    0,    0],
      [0, 0,    0.01, 0,    0,    0],
      [0, 0,    0,    0.01, 0,    0],
      [0, 0,    0,    0,    0.01, 0],
      [0, 0,    0,    0,    0,    0.01]]   # W2 = 0.01 I5
