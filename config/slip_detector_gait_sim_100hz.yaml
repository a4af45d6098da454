# slip_detector profile for 100 Hz gait_sim bags: pass after config/slip_detector.yaml and
# config/slip_detector_gait_sim.yaml (bench_slip_detection_eval.py: --rate-params 100=THIS).
# At 100 Hz the heel-strike impact falls on one or two samples and rings through the 20 Hz
# low-pass with thetaddot_HH troughs down to -3300 deg/s^2 in normal stances, deeper than the
# slips'. A 5-sample running median before the low-pass removes it: on the 100 Hz development
# set (`gait_sim batch --out /tmp/sd_dev100 --normal-steps 60 --slips 10 --seed 778 --rate 100
# --workers 1`, gait_sim af7b24a; 156 normal stances, 7 slips) the lowest normal-stance bound on
# gamma is then -132 deg/s^2 and the highest slip bound -516 deg/s^2; gamma sits between them.
/**/slip_detector:
  ros__parameters:
    indicator:
      median_window: 0.05
      gamma_deg_s2: -800.0
      slide_distance: 0.015
      slide_speed: 0.3
