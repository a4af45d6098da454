# slip_detector profile for 100 Hz gait_sim bags: pass after config/slip_detector.yaml and
# config/slip_detector_gait_sim.yaml (bench_slip_detection_eval.py: --rate-params 100=THIS).
# At 100 Hz the heel-strike impact falls on one or two samples and rings through the 20 Hz
# low-pass with thetaddot_HH troughs down to -3300 deg/s^2 in normal stances, deeper than the
# slips'. A 5-sample running median before the low-pass removes it: on the 100 Hz development
# set (`gait_sim batch --out /tmp/sd_dev100 --normal-steps 60 --slips 10 --seed 778 --rate 100
# --workers 1`, gait_sim af7b24a; 156 normal stances, 7 slips) the lowest normal-stance bound on
# gamma is then -132 deg/s^2 and the highest slip bound -516 deg/s^2; gamma sits between them.
# slide_speed 0.5 (was 0.3; session 7, gait_sim's weight-transfer default gait): the heel now
# lands at 0.25-0.4 m/s and at 100 Hz the EKF's heel-impact transient puts x_s at 15-20 mm with
# xdot_s 0.3-0.4 m/s for 10 ms in a few normal stances (truth < 2 mm), which the 0.3 m/s slide
# rule flagged (5 in 612 and 5 in 1003 normal stances, dev seeds 5011 / 5030). On those sets
# 0.4-0.55 m/s gives 0 false with every slip found at the same latency; 0.35 leaves one
# false, 0.6 misses a slip. Checked on a third 100 Hz dev set (seed 5040, 51 slips, 712
# normal stances): 51/51, 0 false, latency after heel strike 48 / 52 / 60 ms.
/**/slip_detector:
  ros__parameters:
    indicator:
      median_window: 0.05
      gamma_deg_s2: -800.0
      slide_distance: 0.015
      slide_speed: 0.5
