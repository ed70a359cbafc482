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
  reason: "at 500/100 Hz zoh+- has cost ratio 1.00045 on the two-rate loop (spectral radius 0.99005), flown; compare's per-loop picks zoh+- 1.00045; its delay margins: 3.10 ms at the rotors, none (no such loop) of motion-capture latency"
