# One row of a maneuver table: at time t (seconds from the start of the mission), s and tau.
float64 t
float64[3] s        # s_x, s_y, s_phi
float64[3] tau      # tau_x, tau_y, tau_phi
