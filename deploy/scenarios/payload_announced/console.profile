# The 15 % payload of ../mpc_payload (picked up at 8 s), announced to the
# planners, the tracker and the estimator as it is picked up: mass and weight +15 %.
 8.0 set mass_kg 2.53
 8.0 set mg_eff_n 4.6
