"""The paper's experiments reproduced in simulation (``friction_walk experiment``)."""
