# A runtime (DDS) configuration: every key optional. domain (0..232), partition, reliability
# (reliable | best-effort), history_depth (1..1000), max_blocking_s (>= 0), cyclonedds (a
# Cyclone DDS XML configuration, as CYCLONEDDS_URI takes it). Here: loopback only.
# Used by: sdtk run controller|plant --dds-config examples/runtime.yaml
domain: 7
partition: sdtk-example
reliability: best-effort
history_depth: 1
cyclonedds: >-
  <CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
  <AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery>
  </Domain></CycloneDDS>
