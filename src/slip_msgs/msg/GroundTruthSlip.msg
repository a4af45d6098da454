# Simulator ground truth of one foot's heel slip (topic /ground_truth/<side>/slip).
std_msgs/Header header            # stamp = simulation time; frame_id = "world"
string side                       # "left" or "right"
bool in_contact                   # heel/foot touches the floor
bool slipping                     # contact point slides (|xdot_s| above the stick threshold)
builtin_interfaces/Time slip_onset_stamp  # time the current slip started; zero if none yet this stance
float64 x_s                       # [m] heel displacement along x since this stance's heel strike
float64 xdot_s                    # [m/s] heel velocity along x
float64 y_s                       # [m] heel height above the floor
float64 mu_static                 # [-] floor static friction under the heel
float64 mu_dynamic                # [-] floor dynamic friction under the heel
