# The footsteps the running /whole_body_trajectory walks from a seam on (receding horizon, issue 22),
# as the whole-body planner node published it: the first plan of a walk, or a replan joined on.
std_msgs/Header header            # stamp: when stances[0] begins (ROS time); frame_id: the stances' frame
time trajectory_stamp             # header.stamp of the /whole_body_trajectory this belongs to (its time 0)
FootstepStance[] stances          # timing: (dt, dt') of each as the trajectory executes it; the last dt' is 0
bool truncated                    # the footstep plan went on past the last stance (cut to ~wholebody_steps)
