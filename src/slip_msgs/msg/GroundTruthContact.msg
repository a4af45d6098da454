# Simulator ground truth of one shoe's contact (topic /ground_truth/<side>/contact).
std_msgs/Header header            # stamp = simulation time; frame_id = "<side>_shoe"
string side                       # "left" or "right"
bool in_contact                   # the shoe touches the floor
float64 normal_force              # [N] total normal force of the floor on the shoe
float64 friction_force            # [N] total friction along shoe-frame x
geometry_msgs/Point cop           # [m] centre of pressure, shoe frame
bool slipping                     # the contact slides
