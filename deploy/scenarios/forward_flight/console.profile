# The operator's sticks for the forward flight test of the paper's Figures 5 and 6: from
# near hover to forward flight, from a large forward velocity to a large negative one, and
# back to hover (steady flight at 0 m/s). Each line: time [s], forward V [m/s] Z [m]. At
# 12 s a keep-out circle far ahead: forward flight does not enforce regions, so both
# planners refuse it and the flight goes on.
 3 forward 1.0 0.0
 9 forward 3.0 0.0
12 circle 80 0 0.3
15 forward 5.0 -0.2
23 forward 6.0 -0.2
29 forward -4.0 0.0
39 forward -2.0 0.2
47 forward 0.0 0.0
