inner_rate_hz: 500
outer_rate_hz: 100
loops: {pitch: pitch.yaml, roll: roll.yaml, yaw: yaw.yaml, x: x.yaml, y: y.yaml, altitude: altitude.yaml}
limits: {tilt_rad: 0.35}
fallback: {hold_s: 0.1, level_s: 2, descent_rate_m_s: 0.2, max_age_s: 0.15, watchdog_s: 0.1}
