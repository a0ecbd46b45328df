# A footstep plan (DESIGN.md section 6, plan.json) as published by the footstep planner node.
std_msgs/Header header          # frame_id: the frame of the stances (map)
bool plan_found
string reason                   # when no plan: one line a person can act on
FootstepStance[] stances
float64 cost                    # f_cost of the plan [N^2 m^2 s]
float64 epsilon                 # suboptimality bound reached (1 = optimal)
int32 expansions
float64 planning_time           # [s]
