# Subject profile shared by every node (pass it as an extra params file:
#   --ros-args --params-file config/subject.yaml --params-file config/<node>.yaml).
# Default: an adult of 1.75 m and 75 kg. Segment values are Winter's anthropometric table
# (D. A. Winter, Biomechanics and Motor Control of Human Movement, 4th ed., Wiley 2009,
# Table 4.1): length = fraction x height, mass = fraction x body mass, COM and radius of
# gyration as fractions of segment length. Replace them with a lab's own measurements.
/**:
  ros__parameters:
    subject:
      height: 1.75                  # [m]
      mass: 75.0                    # [kg]
      # HAT (head, arms, trunk): greater trochanter to glenohumeral joint, 0.288 H, 0.678 M
      hat_length: 0.504             # [m]
      hat_mass: 50.85               # [kg]
      hat_com_above_hip: 0.1885     # [m] 0.374 of the length above the hip
      hat_inertia: 3.181            # [kg m^2] about its COM, radius of gyration 0.496 L
      # thigh: hip to knee, 0.245 H, 0.100 M each
      thigh_length: 0.429           # [m]
      thigh_mass: 7.5               # [kg]
      thigh_com_from_hip: 0.1857    # [m] 0.433 of the length below the hip
      thigh_inertia: 0.1439         # [kg m^2] radius of gyration 0.323 L
      # shank (leg): knee to ankle, 0.246 H, 0.0465 M each
      shank_length: 0.4305          # [m]
      shank_mass: 3.4875            # [kg]
      shank_com_from_knee: 0.1864   # [m] 0.433 of the length below the knee
      shank_inertia: 0.0589         # [kg m^2] radius of gyration 0.302 L
      # foot: 0.152 H long, ankle 0.039 H above the sole, 0.0145 M each
      foot_length: 0.266            # [m]
      foot_mass: 1.0875             # [kg]
      ankle_height: 0.0683          # [m]
      heel_to_ankle: 0.05           # [m] horizontal distance from the back of the heel to the ankle
      foot_inertia: 0.0174          # [kg m^2] radius of gyration 0.475 L
      # wearable IMU placement along each segment (seed Fig. 5.2(b)); d_t, d_s, l_HH of ch. 5
      imu_thigh_proximal_from_hip: 0.08    # [m] I_t1 below the hip along the thigh
      imu_thigh_distal_from_hip: 0.33      # [m] I_t2 (d_t = 0.25 m)
      imu_shank_proximal_from_knee: 0.08   # [m] I_s1 below the knee along the shank
      imu_shank_distal_from_knee: 0.33     # [m] I_s2 (d_s = 0.25 m)
      imu_heel_from_heel: 0.03             # [m] I_h forward of the back of the heel, on the sole
      imu_heel_height: 0.04                # [m] I_h above the sole
