"""PlannedStance <-> friction_walk/FootstepStance (ros/conversions.py): the feet down, their poses,
the timing and the Q under each sole (what the execution monitor compares the measured force ratio
with) survive the wire; a Q not evaluated travels as 0 and comes back as not evaluated."""

from __future__ import annotations

import io
import math

from friction_walk.msg import FootstepStance
from friction_walk.planning.footsteps import FootPlacement, PlannedStance
from friction_walk.ros.conversions import stance_from_msg, stance_to_msg


def _wire(msg: FootstepStance) -> FootstepStance:
    buf = io.BytesIO()
    msg.serialize(buf)
    return FootstepStance().deserialize(buf.getvalue())


def test_a_stance_round_trips_with_the_quantiles_under_its_soles():
    st = PlannedStance(FootPlacement(0.1, 0.2, 0.3, friction=0.65), FootPlacement(0.4, -0.1, -0.2, friction=0.9),
                       (0.4, 0.25))
    back = stance_from_msg(_wire(stance_to_msg(st)))
    assert back == st


def test_a_foot_in_the_air_and_a_quantile_not_evaluated():
    st = PlannedStance(None, FootPlacement(0.4, -0.1, -0.2), (0.3, 0.2))
    msg = _wire(stance_to_msg(st, timing=(0.5, 0.6)))
    assert not msg.left_in_contact and msg.right_in_contact and msg.right_friction == 0.0
    back = stance_from_msg(msg)
    assert back.left is None and math.isinf(back.right.friction) and back.timing == (0.5, 0.6)
