# Simulator ground truth of the whole body (topic /ground_truth/body).
uint8 PHASE_UNKNOWN = 0            # not yet estimated
uint8 PHASE_S1 = 1                # non-slip single stance
uint8 PHASE_S2 = 2                # non-slip double stance
uint8 PHASE_S3 = 3                # slip single stance
uint8 PHASE_S4 = 4                # slip double stance
uint8 PHASE_FALL = 5              # the walker fell

std_msgs/Header header            # stamp = simulation time; frame_id = "world"
uint8 phase                       # PHASE_* of Fig. 4.2
geometry_msgs/Point com           # [m] centre of mass, world (x forward, z up)
geometry_msgs/Vector3 com_velocity    # [m/s]
float64 zmp_x                     # [m] ZMP / total COP along x, world
string[] joint_names              # e.g. left_hip, left_knee, left_ankle, right_hip, ...
float64[] joint_angles            # [rad] same order as joint_names
float64[] joint_velocities        # [rad/s]
