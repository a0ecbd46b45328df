# What the footstep planner's friction map holds (planning/friction_map.py), published after every
# cloud it fuses: a mission waits on it until each view of a head scan is in the map.
std_msgs/Header header   # frame_id: the map's frame; stamp: the newest cloud's
time[] cloud_stamps      # stamps of the clouds fused within the map's max_age of the newest, oldest first
uint32[] cloud_cells     # voxels each of them observed (same order)
string policy            # how a voxel is made of its observations: fuse (default: every view pooled) | nearest | newest | lowest
