# A keep-out region appears across the path of the 6 m maneuver (from x = -6 m to the
# target at the origin, z = 0): a 0.3 m circle centred on the path at x = -2.5 m.
 1.0 circle -2.5 0.0 0.3
