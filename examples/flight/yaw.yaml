# The yaw loop of flight.yaml beside it (a discrete controller file, written with it by
# `sdtk run demo --save-flight`; see its header). provenance says how sdtk::lab designed it.
kind: controller
Ts: 0.002  # s
Ak: []
Bk: []
Ck: [[]]
Dk: [[-1, -1.0024968827881711]]
provenance:
  Ts: 0.002
  command: u_psi
  design: lqr (sdtk::lab)
  loop: yaw
  method: zoh
  reason: "at 500 Hz zoh has cost_ratio 1.00045, within 0.1 % of the smallest (lqrd 1.00007) and simpler among the methods fit to fly (all: zoh 1.00045; dlqr 1.00007; lqrd 1.00007; continuous 1), spectral radius 0.998002, checked on the linear plant only (no vehicle task), settles from the initial offset in 3.91 s on the linear plant, stable up to Ts = 0.004988 s (2.49 times the lab period), delay margin 3.103 ms (1.55 periods), gain margin [0, 2.494]"
