"""friction_walk: see the friction of the ground from vision and plan biped walking on it.

The library implements Brandão et al., "Material Recognition CNNs and Hierarchical Planning for
Biped Robot Locomotion on Slippery Terrain". It imports no ROS module outside
``friction_walk.ros``, so every algorithm runs and is tested without a ROS master.
"""

import os as _os

# numba's parallel kernels: Debian's and PyPI's TBB builds disagree, so numba would warn on every
# first call before falling back to OpenMP; ask for OpenMP directly (the user's setting wins).
_os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")

__version__ = "0.1.0"
