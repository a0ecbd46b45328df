# One executed footstep as the robot measured it (issue 21; DESIGN.md section 5): what a friction
# memory learns from. Measured from the contact alone, whatever plan put the foot there.
string foot                  # "l" or "r"
geometry_msgs/Pose2D sole    # the sole's pose at touch-down, in the header's frame
time touchdown
time liftoff
float64 measured_rcof        # largest |f_t|/f_n with both forces averaged over 20 ms while loaded
float64 slip                 # [m] largest horizontal sole drift since touch-down while loaded
bool slipped                 # slip > 5 mm
float32[] probabilities      # class mixture under the sole in the plan's map (config/materials.yaml
                             # order); empty when the publisher has no map (the footstep planner fills it)
