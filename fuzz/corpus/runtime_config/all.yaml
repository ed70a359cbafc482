domain: 7
partition: lab
reliability: best-effort
history_depth: 2
max_blocking_s: 0.01
peer_timeout_s: 0.3
security: {dir: certs, identity: plant}
