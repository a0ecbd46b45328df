"""Where the package's data files live, found from this file so no ROS lookup is needed.

The library runs from the source tree (``src/friction_walk`` next to ``urdf/`` and ``config/``),
which is how the catkin devel space and the virtual environment both import it.
"""

from __future__ import annotations

import os
from pathlib import Path

#: The package root: the folder holding package.xml. FRICTION_WALK_ROOT overrides it for installs.
PACKAGE_ROOT = Path(os.environ.get("FRICTION_WALK_ROOT", Path(__file__).resolve().parents[2]))
URDF_DIR = PACKAGE_ROOT / "urdf"
CONFIG_DIR = PACKAGE_ROOT / "config"
SCENARIO_DIR = PACKAGE_ROOT / "scenarios"
ROBOT_URDF = URDF_DIR / "wabian2.urdf"
URDF_DIMENSIONS = URDF_DIR / "wabian2_dimensions.yaml"
MODEL_DIR = PACKAGE_ROOT / "models"
#: The shipped SegNet (trained on synthetic textures; see README "Perception").
DEFAULT_MODEL = MODEL_DIR / "segnet_default.pt"
