"""What the robot learns from its own steps: the friction memory (issue 21)."""
