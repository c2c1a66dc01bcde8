# harrier_console profile (tools/console/command_script.hpp): online customization during
# the 6 m receding horizon maneuver of launch.pbtxt. Time [s] after the console
# starts, then the command.
4.0  set fxb_bounds 0 5          # condition: F_Xb^max 9 N -> 5 N (a damaged fan)
6.0  circle 0 0 50               # environment: a region around the vehicle: refused
7.0  clear regions               # back to no region
8.0  set mass_kg -1              # condition out of its physical range: refused
9.0  clear mass_kg
10.0 set q_diag 0.4 15 4 1 3 0.3 # mission: the x weight divided by 10
11.0 set horizon_s 1.5           # mission: the horizon halved
