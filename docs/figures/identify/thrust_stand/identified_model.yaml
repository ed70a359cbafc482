model: qball_x4
parameters:
  Kf: 120  # N
  Ky: 4  # N m
  delta: 38.420624491667674  # rad/s
  m: 1.3999999999999999  # kg
  l: 0.20000000000000001  # m
  Ixx: 0.029999999999999999  # kg m^2
  Iyy: 0.029999999999999999  # kg m^2
  Izz: 0.040000000000000001  # kg m^2
  g: 9.8100000000000005  # m/s^2
provenance:
  Kf: "not identified (no log determines Kf: step logs without a known command change (step_command)); kept from the base model: 120 N per PWM unit"
  base_model: Table 3.1
  delta: "fitted: 38.4206 rad/s, std 0.787, 95% [31.2087, 45.6326]"
  fit: 957 samples, fit 94.85 %, RMS 0.08631
  logs: ../shared/data/real/thrust_stand_step_0500.csv (step), ../shared/data/real/thrust_stand_step_1200.csv (step), ../shared/data/real/thrust_stand_step_1500.csv (step)
  source: sdtk identify
