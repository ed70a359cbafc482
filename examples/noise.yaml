# A noise file for the Kalman filters of the 5-state X subsystem: x' = A x + B u + G w,
# y = C x + D u + v, E[ww'] = Qn, E[vv'] = Rn (optional G, default I, and cross Nn).
# Here: process noise on the actuator state only, all five states measured.
# Used by: sdtk lqe|dlqe --noise examples/noise.yaml
G: [[0], [0], [0], [0], [1]]
Qn: 1
Rn: [[0.0001, 0, 0, 0, 0],
     [0, 0.01, 0, 0, 0],
     [0, 0, 0.0001, 0, 0],
     [0, 0, 0, 0.01, 0],
     [0, 0, 0, 0, 1]]
