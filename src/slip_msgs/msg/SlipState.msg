# Slip detection and EKF slip estimation of one leg (seed ch. 5), published at the IMU rate.
std_msgs/Header header            # stamp = LegImu sample time; frame_id = "<side>_leg"
string side                       # "left" or "right"
bool in_stance                    # inside the stance window (heel strike .. heel off)
bool ekf_active                   # EKF running (from heel strike, kept 400 ms after a detection)
float64 slip_indicator            # [m/s^2] S_I of (5.12), finite (saturated, never inf/NaN)
float64 slip_threshold            # [m/s^2] S_s in use
bool slip_detected                # flag of Fig. 5.3: S_I >= S_s inside the stance window
builtin_interfaces/Time detection_stamp   # sample time of the first detection in this stance; zero if none
builtin_interfaces/Time heel_strike_stamp # sample time of the current stance's heel strike; zero if none
float64 time_since_heel_strike    # [s] NaN outside stance
float64 x_s                       # [m] EKF heel slip displacement since heel strike (5.5)
float64 xdot_s                    # [m/s] EKF heel slip velocity
float64 q1                        # [rad] EKF shank absolute angle, clockwise positive (Fig. 5.2)
float64 q2                        # [rad] EKF thigh absolute angle, clockwise positive
float64[16] covariance            # row-major 4x4 EKF covariance of [x_s, xdot_s, q1, q2] (SI units squared)
float64 v_hip                     # [m/s] hip forward velocity v_x^Hip from the previous non-slip stance (5.9)
float64 theta_hh_ddot             # [rad/s^2] hip-heel angular acceleration (5.13)
float64 heel_acceleration         # [m/s^2] a_hx, heel accelerometer along the foot (5.8)
