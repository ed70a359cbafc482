# A cascade flight file: the demo's cascade of thesis section 5.6 as `sdtk run demo` flies it,
# composed by sdtk::lab for the defaults (attitude node at 500 Hz on the vehicle, position node at
# 100 Hz on motion capture, LQR pitch and roll, Table 3.1 parameters). Written by `sdtk run demo
# --lockstep --duration 0.2 --save-flight` with these comments added, both by
# `tests/docs/check_flight_example.py --write` (regenerate with it when the design changes: the
# test `docs: examples/flight is what sdtk run demo --save-flight writes` fails until then).
# Used by: sdtk run attitude|position --flight, sdtk run plant --structure cascade --flight,
# sdtk run demo --flight, sdtk plot-flight --flight (docs/runtime.md). Unknown or duplicate keys,
# a loop of the wrong period or size are refused with the file, key and line (exit 2).
# Hz: the attitude node (on board, the IMU channels); its loops have Ts = 1 / this
inner_rate_hz: 500
# Hz: the position node (motion capture); the inner rate is a whole multiple of it
outer_rate_hz: 100
# Discrete controller files (Ak, Bk, Ck, Dk, Ts, provenance), relative to this file, one per loop:
# pitch, roll read [angle, rate, v] - [angle_ref, 0, 0] and write u_theta, u_phi; yaw reads
# [psi, psi'] and writes u_psi; x, y read X - X_ref, Y - Y_ref and write theta_ref, phi_ref (rad);
# altitude reads Z - Z_ref and writes u_z - hover (PWM)
loops:
  pitch: pitch.yaml
  roll: roll.yaml
  yaw: yaw.yaml
  x: x.yaml
  y: y.yaml
  altitude: altitude.yaml
# Optional: the delay compensation models (x+ = A x + B u, y = C x; L the observer gain, which
# may be left out when C = I): a late sample is propagated to now by its age, up to
# fallback.max_age_s
compensation:
  # at the inner rate: [u_theta, u_phi, u_psi] in, the 8 IMU channels out
  attitude:
    A: [[0.99999999999999989, 0.002, 0.0031682385671692576, 0, 0, 0, 0, 0], [0, 0.99999999999999989, 3.152476421492461, 0, 0, 0, 0, 0], [0, 0, 0.97044553354850827, 0, 0, 0, 0, 0], [0, 0, 0, 0.99999999999999989, 0.002, 0.0031682385671692576, 0, 0], [0, 0, 0, 0, 0.99999999999999989, 3.152476421492461, 0, 0], [0, 0, 0, 0, 0, 0.97044553354850827, 0, 0], [0, 0, 0, 0, 0, 0, 0.99999999999999989, 0.002], [0, 0, 0, 0, 0, 0, 0, 0.99999999999999989]]
    B: [[3.1761432830741805e-05, 0, 0], [0.047523578507538869, 0, 0], [0.029554466451491828, 0, 0], [0, 3.1761432830741805e-05, 0], [0, 0.047523578507538869, 0], [0, 0.029554466451491828, 0], [0, 0, 0.00079999999999999993], [0, 0, 0.79999999999999993]]
    C: [[1, 0, 0, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0, 0, 0], [0, 0, 0, 1, 0, 0, 0, 0], [0, 0, 0, 0, 1, 0, 0, 0], [0, 0, 0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 0, 0, 1]]
  # at the outer rate: [theta_ref, phi_ref, u_z - hover] in, [X, Y, Z] out
  position:
    A: [[0.99999999999999956, 0.009999999999999995, 0.00049032848369135601, 1.6125575401747759e-06, 5.562621094418167e-06, 0, 0, 0, 0, 0, 0, 0, 0], [0, 0.99999999999999956, 0.098016560683583692, 0.00047955246173523415, 0.002134245133063855, 0, 0, 0, 0, 0, 0, 0, 0], [0, 0, 0.99673662823690534, 0.0095700364829101464, 0.060777074178705232, 0, 0, 0, 0, 0, 0, 0, 0], [0, 0, -0.91165611268059266, 0.87899805236378425, 10.440744732753497, 0, 0, 0, 0, 0, 0, 0, 0], [0, 0, -0.097881981869565551, -0.013211048578301472, 0.35597865201124823, 0, 0, 0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0.99999999999999956, 0.009999999999999995, -0.00049032848369135601, -1.6125575401747759e-06, -5.562621094418167e-06, 0, 0, 0], [0, 0, 0, 0, 0, 0, 0.99999999999999956, -0.098016560683583692, -0.00047955246173523415, -0.002134245133063855, 0, 0, 0], [0, 0, 0, 0, 0, 0, 0, 0.99673662823690534, 0.0095700364829101464, 0.060777074178705225, 0, 0, 0], [0, 0, 0, 0, 0, 0, 0, -0.91165611268059266, 0.87899805236378425, 10.440744732753494, 0, 0, 0], [0, 0, 0, 0, 0, 0, 0, -0.097881981869565524, -0.013211048578301469, 0.35597865201124795, 0, 0, 0], [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.99999999999999956, 0.009999999999999995, 0.016316916457230941], [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.99999999999999956, 3.1838176817129638], [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.86070797642505759]]
    B: [[1.7151630864381716e-07, 0, 0], [8.3439316416273783e-05, 0, 0], [0.0032633717630946289, 0, 0], [0.91165611268059221, 0, 0], [0.097881981869565482, 0, 0], [0, -1.7151630864381716e-07, 0], [0, -8.3439316416273769e-05, 0], [0, 0.0032633717630946289, 0], [0, 0.91165611268059199, 0], [0, 0.097881981869565454, 0], [0, 0, 0.00082594068562619812], [0, 0, 0.24475374685846407], [0, 0, 0.13929202357494214]]
    C: [[1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0]]
    L: [[0.13187655033238596, 0, 0], [0.93173142571645329, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0.13187655033238596, 0], [0, 0.93173142571645329, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0.13187655033238596], [0, 0, 0.93173142571645318], [0, 0, 6.6821241573648225e-19]]
# rad: |theta_ref| and |phi_ref| at most tilt_rad
limits:
  tilt_rad: 0.34999999999999998
# When data stops (docs/runtime.md, Degradation); watchdog_s and leveller_s are the vehicle's
fallback:
  # s: position data lost: the last attitude set-point held this long
  hold_s: 0.10000000000000001
  # s: then level hover at the dead-reckoned position this long
  level_s: 2
  # m/s: then descend at this rate
  descent_rate_m_s: 0.20000000000000001
  # s: a late sample is compensated up to this age, then stale
  max_age_s: 0.14999999999999999
  # s: the vehicle stops the flight after this long without a command
  watchdog_s: 0.29999999999999999
  # s: the vehicle's own leveller flies after this long without a command
  leveller_s: 0.02
  # 1/s: the attitude node without set-points brakes its velocity at this rate
  brake_gain_1_s: 1.5
  # s: a (re)started position node ramps its reference to the schedule over this
  rejoin_s: 1
