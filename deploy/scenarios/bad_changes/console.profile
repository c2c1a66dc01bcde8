# Each kind of bad change, in hover at the origin: every one is refused with its reason and
# the version (or mission) in force stays; each customization is then cleared (a console version holds every override
# in force, so a bad one left in place would make every later version bad too).
 2.0 set fxb_bounds 0 8            # 1: a good change
 3.0 set q_diag nan 15 4 1 3 0.3   # 2: a non-finite weight: refused
 3.5 clear q_diag                  # 3
 4.0 set r_diag -0.5 0.5           # 4: a negative weight: refused
 4.5 clear r_diag                  # 5
 5.0 set fzb_bounds 2 -2           # 6: a lower bound above its upper bound: refused
 5.5 clear fzb_bounds              # 7
 6.0 circle 0 0 0.5                # 8: a keep-out region containing the vehicle: refused
 6.5 clear regions                 # 9
 7.0 set mass_kg -1                # 10: a model parameter out of its physical range: refused
 7.5 clear mass_kg                 # 11
 8.0 set mg_eff_n 1000             # 12: a weight the actuator cannot hold: refused by the
                                   #     planners, so the estimator and tracker never take it
 8.5 clear mg_eff_n                # 13
 9.0 target 1e9 0                  # a fat-fingered target: refused by both planners and the
                                   #     tracker, the vehicle holds the origin
 9.5 forward 3 1e9                 # forward flight at an altitude off the stand: refused (the
                                   #     console dropped the refused target: this one's is 0 0)
10.0 target 0 0                    # a good mission: in force
