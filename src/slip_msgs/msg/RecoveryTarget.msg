# Balance recovery state and targets of the two-mass LIP (seed ch. 6). Positions are along
# the walking direction in the ground frame of header.frame_id (origin: stance heel at its heel strike).
uint8 PHASE_UNKNOWN = 0            # not yet estimated
uint8 PHASE_S1 = 1                # non-slip single stance
uint8 PHASE_S2 = 2                # non-slip double stance
uint8 PHASE_S3 = 3                # slip single stance
uint8 PHASE_S4 = 4                # slip double stance

std_msgs/Header header            # stamp = sample time of the newest input used
uint8 phase                       # one of PHASE_*
string stance_side                # leading stance leg, "left" or "right"
bool slip_active                  # a slip is being recovered
float64 com_x                     # [m] x_c, COM (6.7)
float64 com_velocity              # [m/s] v_c
float64 x1                        # [m] body mass m1 position
float64 x_s                       # [m] limb mass m2 / stance ankle position
float64 xdot_s                    # [m/s] slip velocity v_s
float64 delta                     # [m] x1 - x_s
float64 capture_point             # [m] xi (6.3), relative to x_s
float64 capture_point_desired     # [m] xi_d (6.15)
float64 zmp                       # [m] u, estimated ZMP
float64 zmp_target                # [m] u_r, commanded ZMP
float64 zmp_limit                 # [m] beta, support-polygon bound on |u_r|
float64 omega                     # [1/s] omega_w (non-slip) or omega_s (slip) in use
float64 slip_duration_predicted   # [s] Delta t = Delta t1 + Delta t2 (ch. 6.4); NaN if no slip
float64 step_time                 # [s] predicted time from now to the compensatory step touch-down; NaN if none
float64 step_length_desired       # [m] d_csl (ch. 6.4); NaN if none
bool compensatory_step_required   # |u_r| would exceed beta
