# shoe_ingest, one instance per shoe (namespaces /left and /right). Sensor positions come from
# config/shoe_geometry.yaml (pass it as a params file too); here: timing, QoS and sensor axes
# as shoe-frame directions (forward, backward, left, right, up, down).
/**/shoe_ingest:
  ros__parameters:
    tolerance: 0.0009          # [s] from the frame's median stamp (< 1 period - jitter)
    max_wait: 0.5              # [s] receive time a sample waits for late partners
    silence_timeout: 0.1       # [s]
    time_jump_reset: 1.0       # [s]
    input_reliability: best_effort
    input_depth: 100
    pressure_cells: 32
    decimation: 1              # publish every n-th frame (the contact models take ~3 ms a frame)
    negative_pressure_limit: 5000.0   # [Pa]
    mounting:
      heel_wrench: {axes: [forward, left, up]}
      forefoot_wrench: {axes: [forward, left, up]}
