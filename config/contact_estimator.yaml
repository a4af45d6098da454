# contact_estimator, one instance per shoe (namespaces /left and /right). Pass
# config/shoe_geometry.yaml as a params file too (the contour comes from shoe.contour_x/y).
/**/contact_estimator:
  ros__parameters:
    model: quasi_static            # quasi_static (Algorithm 1) or lugre (Algorithm 2)
    available_mu: 0.5              # floor friction μ the models assume (Table 2.1: dry 1.05, soap 0.1)
    cell_size: 0.0075              # [m] beam side c (about 300 loaded beams at mid-stance)
    contact_force_threshold: 20.0  # [N] F_n below this is swing: MODEL_NONE, empty grids
    loaded_pressure_fraction: 0.03 # beams under 3 % of the peak pressure are not in contact
    saturation_pressure: 1.0e6     # [Pa] a cell at or above this is saturated (excluded)
    dead_cell_frames: 20           # loaded frames a cell may read 0 beside loaded cells
    dead_cell_neighbour_pressure: 2.0e4   # [Pa]
    max_bad_cell_fraction: 0.5     # more unusable cells -> no patch (ERROR)
    max_skew: 0.005                # [s]
    # normal-load model (2.1)-(2.5)
    peak_mode: sensor_cop          # or seed (both log-normal modes at the measured peak)
    sigma_initial: 0.4             # Table 2.1 σ_Heel
    sigma_smoothing: 0.05
    legendre_ridge: 0.05
    # quasi-static beam-spring network (2.6)-(2.11)
    youngs_modulus: 4.0e6          # [Pa] urethane sole
    poisson_ratio: 0.49
    sole_height: 0.005             # [m] h, Table 2.1
    bending_share_max: 0.5
    ramp_steps: 1
    # LuGre/beam network (3.1)-(3.9) on the sole
    lugre_mu_c_ratio: 0.75         # μ_C / μ_S (Table 3.1: 0.57 / 0.76)
    lugre_k_total: 2.0e6           # [N/m]
    lugre_sigma0_total: 2.0e7      # [N/m]
    lugre_sigma2_total: 1.0        # [N s/m]
    lugre_v_s: 0.002               # [m/s]
    lugre_h_max: 0.002             # [s]
    lugre_scheme: split            # split (real time) or exponential (accurate, ~10x the cost)
    lugre_max_steps: 10            # per frame (real-time budget; steps never shorter than dt/10)
    # the normal-load fit + beam network every 1/patch_rate of stamp time (0 = every frame);
    # the other frames: this frame's COP, forces and RCOF with the last patch's grids. 10 Hz
    # because only the F/T resultant feeds balance_controller (fresh on every frame) and the
    # grids feed display and slip_eval's slip_ratio; two shoe nodes took ~1.6 cores here at
    # 200 Hz, 0.25 at 25 Hz, 0.21 at 10 Hz (a solve takes ~4-6 ms)
    patch_rate: 10.0
    publish_image: true
    image_rate: 10.0               # [Hz] image at most this often, on a solve (0 = every solve)
    image_scale: 8
