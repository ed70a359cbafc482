# The pitch loop of flight.yaml beside it (a discrete controller file, written with it by
# `sdtk run demo --save-flight`; see its header). provenance says how sdtk::lab designed it.
kind: controller
Ts: 0.002  # s
Ak: []
Bk: []
Ck: [[]]
Dk: [[-1.0000000000000153, -0.12914801341805321, -4.3433674958635731]]
provenance:
  Ts: 0.002
  command: u_theta
  design: lqr (sdtk::lab)
  loop: pitch
  method: zoh
  reason: "at 500 Hz zoh has cost_ratio 1.00053, within 0.1 % of the smallest (lqrd 1.00012) and simpler among the methods fit to fly (all: zoh 1.00053; dlqr 1.00012; lqrd 1.00012; continuous 1), spectral radius 0.980183, checked on the linear plant only (no vehicle task), settles from the initial offset in 0.418 s on the linear plant, stable up to Ts = 0.03042 s (15.2 times the lab period), delay margin 15 ms (7.5 periods), gain margin [0, 15.35]"
