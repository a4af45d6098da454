# One smart-shoe sample: both 6-DOF force/torque sensors and the pressure array, aligned by
# shoe_ingest. Wrenches are the forces the FLOOR exerts on the shoe, rotated into the shoe
# frame (see PressureArray) and expressed about the shoe-frame origin.
std_msgs/Header header                  # stamp = common sample time; frame_id = "<side>_shoe"
string side                             # "left" or "right"
geometry_msgs/Wrench heel_wrench        # [N, N m] hindfoot sensor
geometry_msgs/Wrench forefoot_wrench    # [N, N m] forefoot sensor
float32[] pressure                      # [Pa] pressure cells (>= 0)
float32[] cell_x                        # [m] cell centres, shoe frame
float32[] cell_y                        # [m]
float32[] cell_area                     # [m^2]
float64 max_skew                        # [s] largest |sample stamp - header.stamp| of the three inputs
uint32 sequence                         # [-] count of SmartShoe frames published by this ingest instance
