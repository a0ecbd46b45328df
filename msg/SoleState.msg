# One sole as the robot's contact estimator sees it while walking (the sim publishes these; the
# mission's execution monitor watches them: issue 22).
string foot          # "l" or "r"
uint32 touchdown     # which touch-down of this foot since the walk began (from 1; 0: none yet)
bool loaded          # it carries more than the contact force (config/world.yaml contact_normal_force)
float64 slip         # [m] horizontal drift of the sole since that touch-down, while loaded (0 in the air)
float64 held_ratio   # largest |f_t|/f_n since that touch-down on forces averaged over the window below,
                     # counted while the sole carries at least the load share below; NaN: none yet
