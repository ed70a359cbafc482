# QBall-X4 parameters, Table 3.1 of the thesis (SI units). Every command takes --model FILE;
# `sdtk identify --out DIR` writes a file of this form with the fitted delta and Kf.
model: qball_x4
parameters:
  Kf: 120      # thrust gain, N
  Ky: 4        # reaction torque gain, N m
  delta: 15    # motor bandwidth, rad/s
  m: 1.4       # mass, kg
  l: 0.2       # arm length, m
  Ixx: 0.03    # kg m^2
  Iyy: 0.03    # kg m^2
  Izz: 0.04    # kg m^2
  g: 9.81      # m/s^2
