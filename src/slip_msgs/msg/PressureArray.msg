# Smart-shoe insole pressure cells, in the shoe frame.
# Shoe frame (REP-103): origin at the rearmost point of the sole, x forward along the shoe's
# long axis, y to the left, z up (normal to the sole).
std_msgs/Header header     # stamp = sample time; frame_id = "<side>_shoe"
float32[] pressure         # [Pa] normal pressure of each cell (>= 0)
float32[] cell_x           # [m] cell centre, shoe-frame x (same length as pressure)
float32[] cell_y           # [m] cell centre, shoe-frame y
float32[] cell_area        # [m^2] sensing area of each cell
