# Smart-shoe geometry shared by shoe_ingest, contact_estimator and gait_sim.
# Shoe frame (REP-103): origin at the rearmost point of the sole, x forward, y left, z up.
# The contour is for a LEFT shoe; a right shoe mirrors y. The 32 pressure cells are a 8 x 4 grid
# clipped to the contour (row-major from the heel), each of cell_area.
/**:
  ros__parameters:
    shoe:
      length: 0.27                # [m]
      # sole contour polygon, counter-clockwise, shoe frame x (m)
      contour_x: [0.000, 0.010, 0.040, 0.080, 0.130, 0.180, 0.220, 0.250, 0.265, 0.270, 0.262, 0.240, 0.200, 0.150, 0.100, 0.060, 0.030, 0.008]
      # ... and y (m)
      contour_y: [0.000, -0.025, -0.035, -0.036, -0.040, -0.046, -0.048, -0.040, -0.022, 0.000, 0.025, 0.043, 0.050, 0.044, 0.036, 0.036, 0.032, 0.020]
      # pressure array: 8 rows along x, 4 columns along y
      pressure_rows_x: [0.020, 0.050, 0.080, 0.110, 0.140, 0.170, 0.205, 0.240]   # [m]
      pressure_cols_y: [-0.027, -0.009, 0.009, 0.027]                             # [m]
      pressure_cell_area: 0.0002   # [m^2] 2 cm^2 sensing area per cell
      # six-axis force/torque sensors under the sole (hindfoot and forefoot), sensor origin in
      # the shoe frame; their axes are given per sensor in config/shoe_ingest.yaml
      heel_sensor_position: [0.045, 0.0, 0.015]       # [m]
      forefoot_sensor_position: [0.195, 0.0, 0.015]   # [m]
