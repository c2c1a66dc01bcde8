# Actuator damage in forward flight: F_Xb^max drops from 9 N to 4 N at 18 s. Lift carries
# part of the weight at speed, so forward flight goes on; hover (4 N) is then not flyable.
 3 forward 2.0 0.0
 9 forward 5.0 0.0
18 set fxb_bounds 0 4          # the damaged fan
24 forward 4.0 0.0             # 3.7 N in steady flight: flown
32 forward 5.0 0.0             # 3.2 N: flown
38 forward 0.0 0.0             # hover needs 4 N: not flown, 5 m/s goes on
