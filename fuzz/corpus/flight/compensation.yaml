inner_rate_hz: 500
outer_rate_hz: 100
loops:
  pitch: pitch.yaml
  roll: roll.yaml
  yaw: yaw.yaml
  x: x.yaml
  y: y.yaml
  altitude: altitude.yaml
compensation:
  attitude: {A: [[1, 0.002], [0, 1]], B: [[0], [0.002]], C: [[1, 0]], L: [[0.5], [0.1]]}
  position: {A: [[1]], B: [[0.01]], C: [[1]]}
