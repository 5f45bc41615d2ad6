# A whole maneuver table, interpolated by the planner. Waypoint times are relative to the moment
# the planner accepts the mission; the first waypoint must have t = 0.
string interpolation            # natural_cubic or pchip ("" = pchip)
ManeuverWaypoint[] waypoints
