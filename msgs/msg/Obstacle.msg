# A static convex polygon obstacle (eq:obstacle_constraint of the paper): vertices in order, either orientation.
string name
float64[] x    # vertex x coordinates (m, world frame)
float64[] y    # vertex y coordinates, same length as x
