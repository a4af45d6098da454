# Tall, heavy subject for gait_sim batches (1.85 m, 90 kg): config/subject.yaml's schema,
# segment values from Winter's table (gait_sim.core.anthropometrics.subject_from_height_mass).
# Use: gait_sim batch --subject config/subject_tall_heavy.yaml ... (or --params-file for nodes).
/**:
  ros__parameters:
    subject:
      height: 1.85
      mass: 90.0
      hat_length: 0.5328
      hat_mass: 61.02
      hat_com_above_hip: 0.19927
      hat_inertia: 4.26151
      thigh_length: 0.45325
      thigh_mass: 9.0
      thigh_com_from_hip: 0.19626
      thigh_inertia: 0.1929
      shank_length: 0.4551
      shank_mass: 4.185
      shank_com_from_knee: 0.19706
      shank_inertia: 0.07905
      foot_length: 0.2812
      foot_mass: 1.305
      ankle_height: 0.07215
      heel_to_ankle: 0.05286
      foot_inertia: 0.02328
      imu_thigh_proximal_from_hip: 0.08457
      imu_thigh_distal_from_hip: 0.34886
      imu_shank_proximal_from_knee: 0.08457
      imu_shank_distal_from_knee: 0.34886
      imu_heel_from_heel: 0.03171
      imu_heel_height: 0.04229
