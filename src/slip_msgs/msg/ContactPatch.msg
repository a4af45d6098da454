# Shoe-floor contact patch estimate of one shoe (seed ch. 2-3), in the shoe frame (see
# PressureArray). Grids are row-major, rows along shoe-frame x, cols along y:
# cell (i, j) centre = (origin_x + i * cell_size, origin_y + j * cell_size).
uint8 MODEL_NONE = 0                  # no contact or no valid estimate: grids empty
uint8 MODEL_QUASI_STATIC = 1          # beam-spring network, Algorithm 1
uint8 MODEL_LUGRE = 2                 # LuGre/beam network, Algorithm 2
uint8 CELL_OUTSIDE = 0                # cell outside the contact contour / not loaded
uint8 CELL_STICK = 1                  # loaded, sticking
uint8 CELL_SLIP = 2                   # loaded, sliding

std_msgs/Header header                # stamp = SmartShoe sample time; frame_id = "<side>_shoe"
string side                           # "left" or "right"
uint8 model                           # one of MODEL_*
bool in_contact                       # the shoe carries load above the contact threshold
uint32 rows                           # [-] grid size along x
uint32 cols                           # [-] grid size along y
float64 cell_size                     # [m] beam side c
float64 origin_x                      # [m] centre of cell (0, 0), shoe frame
float64 origin_y                      # [m]
float32[] normal_pressure             # [Pa] rows*cols normal load distribution f_n (2.1)
float32[] friction_x                  # [Pa] rows*cols shear traction along x
float32[] friction_y                  # [Pa] rows*cols shear traction along y
float32[] deformation_x               # [m] rows*cols beam tip deformation along x
float32[] deformation_y               # [m] rows*cols beam tip deformation along y
uint8[] cell_state                    # rows*cols CELL_* mask
geometry_msgs/Point cop               # [m] centre of pressure, shoe frame (z = 0)
geometry_msgs/Vector3 total_force     # [N] floor-on-shoe force, shoe frame (z = normal force)
float64 normal_force                  # [N] total normal force F_n
float64 tangential_force              # [N] |F_t|
float64 rcof                          # [-] required coefficient of friction |F_t| / F_n; NaN without contact
float64 available_mu                  # [-] friction coefficient the model assumed
float64 slip_ratio                    # [-] fraction of loaded cells that slip (0..1)
bool whole_patch_slip                 # every loaded cell slips
