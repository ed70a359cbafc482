# The roll loop of flight.yaml beside it (a discrete controller file, written with it by
# `sdtk run demo --save-flight`; see its header). provenance says how sdtk::lab designed it.
kind: controller
Ts: 0.002  # s
Ak: []
Bk: []
Ck: [[]]
Dk: [[-0.93693924818993424, -0.12195577851625612, -4.2038894750480704]]
provenance:
  Ts: 0.002
  command: u_phi
  design: lqr (sdtk::lab)
  loop: roll
  method: dlqr
  reason: "at 500/100 Hz dlqr+zoh has cost ratio 0.990303 on the two-rate loop (spectral radius 0.979032), flown; compare's per-loop picks zoh+dh2c 1.00545; its delay margins: 15.55 ms at the rotors, 211.18 ms of motion-capture latency"
