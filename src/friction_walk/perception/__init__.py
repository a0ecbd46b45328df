"""Friction from vision (paper section III): SegNet material probabilities per pixel, and the
friction mixture of eq. (1) with its mean, cdf and exact (1-η)-quantile of eq. (4).

No ROS imports here: the perception node in ``friction_walk.ros`` wraps these functions.
"""
