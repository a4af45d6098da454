# imu_ingest, one instance per leg (namespaces /left and /right).
# mounting.<imu>.axes: anatomical directions (body upright) of the sensor's x, y, z axes;
# the LegImu segment frames are thigh/shank [superior, anterior, left] and heel
# [anterior, inferior, left] (slip_msgs/msg/LegImu.msg). Default hardware here: IMUs strapped
# on the lateral side with x along the segment; on the right leg that turns y and z around.
/left/imu_ingest:
  ros__parameters:
    tolerance: 0.0009          # [s] a sample stamp may be this far from its frame's median
    max_wait: 0.5              # [s] a sample waits this long (receive time) for late partners
    silence_timeout: 0.1       # [s] a sensor this far behind is reported silent
    time_jump_reset: 1.0       # [s] backwards jump treated as a time reset (looped bag)
    input_reliability: best_effort
    input_depth: 100
    mounting:
      thigh_proximal: {axes: [superior, anterior, left], misalignment_rpy_deg: [0.0, 0.0, 0.0]}
      thigh_distal: {axes: [superior, anterior, left], misalignment_rpy_deg: [0.0, 0.0, 0.0]}
      shank_proximal: {axes: [superior, anterior, left], misalignment_rpy_deg: [0.0, 0.0, 0.0]}
      shank_distal: {axes: [superior, anterior, left], misalignment_rpy_deg: [0.0, 0.0, 0.0]}
      heel: {axes: [anterior, inferior, left], misalignment_rpy_deg: [0.0, 0.0, 0.0]}
/right/imu_ingest:
  ros__parameters:
    tolerance: 0.0009
    max_wait: 0.5
    silence_timeout: 0.1
    time_jump_reset: 1.0
    input_reliability: best_effort
    input_depth: 100
    mounting:
      thigh_proximal: {axes: [superior, posterior, right], misalignment_rpy_deg: [0.0, 0.0, 0.0]}
      thigh_distal: {axes: [superior, posterior, right], misalignment_rpy_deg: [0.0, 0.0, 0.0]}
      shank_proximal: {axes: [superior, posterior, right], misalignment_rpy_deg: [0.0, 0.0, 0.0]}
      shank_distal: {axes: [superior, posterior, right], misalignment_rpy_deg: [0.0, 0.0, 0.0]}
      heel: {axes: [anterior, superior, right], misalignment_rpy_deg: [0.0, 0.0, 0.0]}
