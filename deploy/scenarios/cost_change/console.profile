# Cost changes during the 6 m receding horizon maneuver.
 2.0 set q_diag 0.4 15 4 1 3 0.3   # the x weight divided by 10
 6.0 set horizon_s 1.5             # the horizon halved
