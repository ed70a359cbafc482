parameters: {Kf: 120, delta: 15}
actuator_limits: {motor_pwm_min: 0, motor_pwm_max: 0.05}
provenance: {source: thesis}
identified:
  delta: {value: 15, std: 1, unit: rad/s, identifiable: true, logs: a.csv}
  Kf: {value: 121, std: 0, unit: N per PWM unit, identifiable: false, reason: constant commaænd}
