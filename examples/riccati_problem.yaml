# A Riccati problem file: A, B, Q, R required; S (cross term, default 0) and E (default I).
#   CARE: A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S') + Q = 0,  K = R^-1 (B'XE + S')
# Here: a double integrator (position, velocity) with Q = diag(1, 0.1), R = 0.01.
# Used by: sdtk care --problem examples/riccati_problem.yaml (dare reads the same keys, A discrete)
A: [[0, 1],
    [0, 0]]
B: [[0], [1]]
Q: [[1, 0],
    [0, 0.1]]
R: 0.01
