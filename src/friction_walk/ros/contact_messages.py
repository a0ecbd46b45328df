"""Executed footsteps <-> friction_walk/ContactObservations (``/friction/contact_observations``,
issue 21). The sim (or a robot's contact estimator) publishes what each footstep measured; the
footstep planner, which holds the map, adds the class mixture under each sole and learns from it."""

from __future__ import annotations

import math

import rospy
from geometry_msgs.msg import Pose2D

from friction_walk.contact_records import ExecutedFootstep
from friction_walk.msg import ContactObservation, ContactObservations
from friction_walk.ros.conversions import MessageError


def footsteps_to_msg(steps: list[ExecutedFootstep], start: float, frame_id: str, stamp: rospy.Time) -> ContactObservations:
    """The footsteps of one execution that began at sim time ``start`` [s]."""
    out = ContactObservations()
    out.header.stamp, out.header.frame_id = stamp, frame_id
    for s in steps:
        out.contacts.append(ContactObservation(
            foot=s.foot, sole=Pose2D(x=s.x, y=s.y, theta=s.yaw), touchdown=rospy.Time.from_sec(start + s.touchdown),
            liftoff=rospy.Time.from_sec(start + s.liftoff), measured_rcof=s.measured_rcof, slip=s.slip_m,
            slipped=s.slipped, probabilities=list(s.probabilities or [])))
    return out


def footsteps_from_msg(msg: ContactObservations, n_classes: int) -> list[dict]:
    """The footsteps as the friction memory takes them (``FrictionMemory.observe_contacts``);
    ``probabilities`` None where the message carries none. Raises MessageError for a footstep
    that is no measurement (unknown foot, non-finite pose or ratio, a mixture of the wrong size)."""
    out = []
    for i, c in enumerate(msg.contacts):
        where = f"contact {i}"
        if c.foot not in ("l", "r"):
            raise MessageError(f"{where}: foot {c.foot!r} is neither 'l' nor 'r'")
        values = (c.sole.x, c.sole.y, c.sole.theta, c.measured_rcof)
        if not all(math.isfinite(v) for v in values) or c.measured_rcof < 0:
            raise MessageError(f"{where}: pose and measured_rcof must be finite (measured_rcof >= 0), got {values}")
        probs = list(c.probabilities)
        if probs and (len(probs) != n_classes or not all(math.isfinite(p) and p >= 0 for p in probs) or sum(probs) <= 0):
            raise MessageError(f"{where}: {len(probs)} class probabilities; config/materials.yaml has {n_classes} "
                               f"classes (non-negative, summing above 0), or send none")
        out.append({"foot": c.foot, "x": c.sole.x, "y": c.sole.y, "yaw": c.sole.theta,
                    "measured_rcof": c.measured_rcof, "slipped": bool(c.slipped), "slip_m": c.slip,
                    "probabilities": probs or None})
    return out
