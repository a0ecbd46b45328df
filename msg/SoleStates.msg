# Both soles during a walk, at the monitor's rate (/sim/sole_states; issue 22).
std_msgs/Header header   # stamp: when measured
SoleState[] soles
float64 load_share       # held_ratio counts while a sole carries at least this share of the weight
float64 window           # [s] ... on forces averaged this long
