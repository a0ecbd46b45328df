# What happened while the simulated robot executed a trajectory (published by the sim node).
std_msgs/Header header
bool fell
string fall_reason         # empty when the robot did not fall
float64 fall_time          # [s] from the trajectory start; -1 when it did not fall
float64 duration           # [s] executed (trajectory + settling)
float64 max_slip           # [m] largest horizontal sole displacement while in contact
float64 max_measured_rcof  # largest tangential / normal force ratio of a foot held 20 ms while it carries
                           # >= 10 % of the weight (touch-down impulses are no friction demand)
