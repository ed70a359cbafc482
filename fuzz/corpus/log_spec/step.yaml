kind: step
time: 1
output: 2
time_scale: 0.001
from: 0.5
to: 2
step_command: 0.1
