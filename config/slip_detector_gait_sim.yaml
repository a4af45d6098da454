# slip_detector profile for gait_sim bags: pass after config/slip_detector.yaml.
# gamma from `slip_calibrate --rule envelope` on 10 gait_sim normal-walking bags (batch seeds
# 1001 and 1002, 170 stances) with a 20 ms blanking after heel strike: gait_sim's heel strikes
# skid and ring for ~20 ms (thetaddot_HH down to -700 deg/s^2 in normal stances).
# Regenerate: slip_calibrate NORMAL_BAGS --rule envelope --out this_file \
#   --params-file config/subject.yaml --params-file config/slip_detector.yaml \
#   --params-file config/slip_detector_gait_sim.yaml
/**/slip_detector:
  ros__parameters:
    indicator:
      blanking_time: 0.02
      gamma_deg_s2: -560.9
      slip_threshold: 1.57
