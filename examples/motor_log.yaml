# A log column mapping for sdtk identify --config (the keys of the flags, with _): here for
# examples/motor_log.csv, a thrust-stand log with a header row t,u,y (s, PWM, N).
# Used by: sdtk identify examples/motor_log.csv --config examples/motor_log.yaml
kind: stand
time: t
input: u
output: y
input_unit: PWM
output_unit: N
