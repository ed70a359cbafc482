A: [[0.9]]
B: [[0.1, 0.2]]
C: [[1]]
D: [[0, 0]]
Ts: 0.002
provenance: {design: lqr, method: zoh}
