# gait_sim: simulator parameters (ROS params file; the CLI reads the same file with --config).
# Pass config/subject.yaml and config/shoe_geometry.yaml too for the subject and the shoe.
/**/gait_sim:
  ros__parameters:
    speed: 1.2                   # [m/s] commanded walking speed (0.8..1.8)
    rate: 1000.0                 # [Hz] sensor output rate (must divide 1000: 100, 200, 250, 500, 1000)
    duration: 8.0                # [s]
    seed: 0
    floor_mu_static: 1.05        # dry floor, seed Table 2.1
    floor_mu_dynamic: 0.75
    reaction_delay: 0.2          # [s] slip onset to the compensatory reaction (seed ch. 6.7)
    harness_max_force: 60.0      # [N] saturation of the horizontal hip guide force (0: off)
    truth_rate: 0.0              # [Hz] ground-truth slip/contact/body rate (0: the sensor rate)
    # gait:                      # optional GaitParams overrides (gait_sim.core.controller),
    #   preswing_phase_rate: 0.9 # recorded in the bag metadata as gait.<name>; none by default.
    #   kp_ankle_preswing: 400.0 # This pair: double stance 23.0 -> 25.0 % at 1.2 m/s, but the
    #                            # leading foot unloads to 0.22 BW in weight acceptance at
    #                            # 1.0 m/s (docs/gait_sim.md, "Double stance")
    #   ds_transfer: 0.0         # the double-stance weight-transfer law is the default since
    #   retraction_start: 0.85   # session 7 (27.9 % at 1.2 m/s); these three give the gait
    #   retraction: 0.12         # before it (SESSION5_GAIT, 23.0 %; docs/gait_sim.md,
    #                            # "Double stance")
    imu:
      accel_noise: 0.04          # [m/s^2] white noise std per sample
      gyro_noise: 0.004          # [rad/s]
      accel_bias: 0.05           # [m/s^2] std of the constant bias per sensor
      gyro_bias: 0.005           # [rad/s]
      accel_drift: 0.002         # [m/s^2/sqrt(s)] bias random walk
      gyro_drift: 0.0003         # [rad/s/sqrt(s)]
      misalignment_deg: 1.0      # [deg] std of the random mounting misalignment per axis
      stamp_jitter: 0.0002       # [s] header stamp jitter std
      dropout: 0.0               # [-] probability of a lost sample
    shoe_noise:
      force: 1.0                 # [N]
      moment: 0.05               # [N m]
      pressure: 300.0            # [Pa]
    # sensor mounting: anatomical directions of each sensor's x, y, z axes (same schema as
    # config/imu_ingest.yaml); right-leg sensors are strapped laterally, turning y and z around
    mounting:
      left:
        thigh_proximal: [superior, anterior, left]
        thigh_distal: [superior, anterior, left]
        shank_proximal: [superior, anterior, left]
        shank_distal: [superior, anterior, left]
        heel: [anterior, inferior, left]
      right:
        thigh_proximal: [superior, posterior, right]
        thigh_distal: [superior, posterior, right]
        shank_proximal: [superior, posterior, right]
        shank_distal: [superior, posterior, right]
        heel: [anterior, superior, right]
