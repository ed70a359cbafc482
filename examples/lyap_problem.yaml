# A Lyapunov problem file: A and Q required, optionally B (Sylvester) or E (descriptor), not both.
#   lyap: A X + X A' + Q = 0;  dlyap: A X A' - X + Q = 0 (Octave's conventions)
# Here: the controllability Gramian of a lightly damped oscillator (1 rad/s, damping 0.1)
# driven on its velocity, Q = B B'.
# Used by: sdtk lyap --problem examples/lyap_problem.yaml
A: [[0, 1],
    [-1, -0.2]]
Q: [[0, 0],
    [0, 1]]
