# QBall-X4 parameters, Table 3.1 of the thesis (SI units). Every command takes --model FILE;
# `sdtk identify --out DIR` writes a file of this form with the fitted delta and Kf (and an
# `identified` map recording, per parameter, its unit, whether it is identifiable and from
# which logs; `compare --model` refuses a parameter marked not identifiable).
model: qball_x4
parameters:
  Kf: 120      # thrust gain, N per PWM unit (per rotor)
  Ky: 4        # reaction torque gain, N m per PWM unit
  delta: 15    # motor bandwidth, rad/s
  m: 1.4       # mass, kg
  l: 0.2       # arm length, m
  Ixx: 0.03    # kg m^2
  Iyy: 0.03    # kg m^2
  Izz: 0.04    # kg m^2
  g: 9.81      # m/s^2
# Each motor's absolute PWM command range, applied to the four motors after the mixing
# u1,3 = u_z +- u_theta + u_psi, u2,4 = u_z +- u_phi - u_psi (every simulation, compare's and
# the runtime plant's, saturates here). The thesis states no range: ASSUMPTION, rotors that
# cannot reverse their thrust (0) and a thrust-to-weight ratio of 2 (twice the hover command
# m g / (4 Kf) = 0.0286125), i.e. hover +- 0.0286 PWM per motor. Without this map the same
# range follows the parameters (2 x hover).
actuator_limits:
  motor_pwm_min: 0
  motor_pwm_max: 0.057225
