model: qball_x4
parameters:
  Kf: 0.00016409044061811359  # N
  Ky: 4  # N m
  delta: 17.551770219704743  # rad/s
  m: 1.3999999999999999  # kg
  l: 0.20000000000000001  # m
  Ixx: 0.029999999999999999  # kg m^2
  Iyy: 0.029999999999999999  # kg m^2
  Izz: 0.040000000000000001  # kg m^2
  g: 9.8100000000000005  # m/s^2
provenance:
  Kf: "fitted: 0.00016409 m/s^2 per cmd_thrust unit (std 3.26e-06; NOT IDENTIFIABLE: relative standard error 0.343 exceeds 0.255). This is the gain of the logged experiment, in its own units: the QBall-X4 Kf is N per PWM unit per rotor, so it is that only for a QBall rotor logged in N against PWM; for a flight log it is specific force per command unit (thrust / mass)"
  base_model: Table 3.1
  delta: "fitted: 17.5518 rad/s, std 2.47, 95% [-2.03115, 37.1347]; NOT IDENTIFIABLE: relative standard error 0.569 exceeds 0.255"
  fit: 16048 samples, fit 7.88 %, RMS 0.8125
  logs: ../shared/data/real/crazyflie_flight_thrust_accz.csv (flight)
  source: sdtk identify
