# One IMU sample rotated into its segment frame (see LegImu for the frames).
builtin_interfaces/Time stamp               # original sensor sample time of this IMU
geometry_msgs/Vector3 angular_velocity      # [rad/s] gyroscope, segment frame
geometry_msgs/Vector3 linear_acceleration   # [m/s^2] specific force (gravity included), segment frame
