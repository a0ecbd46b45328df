# One stance of a footstep plan (DESIGN.md section 6: plan.json "stances").
# A foot not in contact has *_in_contact = false and its pose is to be ignored.
bool left_in_contact
geometry_msgs/Pose2D left     # sole frame x [m], y [m], theta = yaw [rad] in the map frame
bool right_in_contact
geometry_msgs/Pose2D right
float64[2] timing             # p = (dt, dt') [s]: time to midstance and from midstance onwards
float64 left_friction         # the friction quantile Q the plan counted on under each sole (0: not given;
float64 right_friction        # the execution monitor then has nothing to compare the measured ratio with)
