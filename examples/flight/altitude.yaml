# The altitude loop of flight.yaml beside it (a discrete controller file, written with it by
# `sdtk run demo --save-flight`; see its header). provenance says how sdtk::lab designed it.
kind: controller
Ts: 0.01  # s
Ak: [[0.85857917605553968, 0.0096732337693725065, 0.013475467179350277], [-0.9989870452366546, 0.90316827747471939, 2.3418015788952413], [-0.038275905721568512, -0.055107988130589917, 0.38150743976487222]]
Bk: [[0.1408086786083888], [0.81758798446533731], [-0.06496027584357951]]
Ck: [[-0.27478892717051545, -0.39562917327380631, -3.4402582743897407]]
Dk: [[-0.46636034265543885]]
provenance:
  Ts: 0.01
  command: u_z
  design: lqr output feedback, inner loop closed (sdtk::lab)
  loop: altitude
  method: dh2c
  reason: "at 500/100 Hz -+dh2c has cost ratio 1.00188 on the two-rate loop (spectral radius 0.980197), flown; compare's per-loop picks -+dh2c 1.00188; its delay margins: none (no such loop) at the rotors, 129.87 ms of motion-capture latency"
