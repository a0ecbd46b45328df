"""The robot model: URDF generation, kinematics and dynamics (Pinocchio), analytic leg IK."""
