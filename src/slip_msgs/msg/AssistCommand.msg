# What the knee assistive device (ROKAD) of one leg should do (seed ch. 6.6-6.7).
# Knee angle: 0 = full extension, flexion positive. Torque: flexion positive.
# The driver computes tau = K (theta_d - theta) + B (thetadot_d - thetadot) + tau_ff and
# saturates it to min(torque_limit, 90 N m).
uint8 MODE_DISENGAGED = 0         # motor off, clutch released: free knee
uint8 MODE_IMPEDANCE = 1          # clutch engaged, impedance targets + feed-forward torque
uint8 ASSIST_NONE = 0             # no assist (normal walking)
uint8 ASSIST_PRIMARY_FLEXION = 1  # primary response: knee flexion moment
uint8 ASSIST_SECONDARY_EXTENSION = 2  # secondary response: extension support

std_msgs/Header header            # stamp = sample time of the input that produced the command
string side                       # leg that wears the device
uint8 mode                        # MODE_*
uint8 assist_phase                # ASSIST_*
float64 knee_angle_target         # [rad] theta_d (0 .. 2.094)
float64 knee_velocity_target      # [rad/s] thetadot_d
float64 stiffness                 # [N m/rad] K >= 0
float64 damping                   # [N m s/rad] B >= 0
float64 feedforward_torque        # [N m] tau_ff
float64 torque_limit              # [N m] |tau| bound for this command (<= 90)
float64 duration                  # [s] the command expires this long after header.stamp
