loops: {pitch: [pitch.yaml], roll: roll.yaml, yaw: yaw.yaml, x: x.yaml, y: y.yaml, altitude: altitude.yaml}
