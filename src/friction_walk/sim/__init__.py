"""PyBullet stands in for the robot and the lab: physics, rendering, execution reports."""
