"""Private-parameter access with validation, so a node says which parameter is wrong at start-up."""

from __future__ import annotations

from typing import Callable, TypeVar

import rospy

from friction_walk.errors import FrictionWalkError

T = TypeVar("T")


class ParameterError(FrictionWalkError):
    """A ROS parameter is missing or has an unusable value."""


def get_param(name: str, default: T, check: Callable[[T], bool] | None = None, what: str = "") -> T:
    """``rospy.get_param(name, default)`` converted to the default's type and validated."""
    raw = rospy.get_param(name, default)
    try:
        value = type(default)(raw) if default is not None else raw
    except (TypeError, ValueError) as exc:
        msg = f"parameter {rospy.resolve_name(name)} = {raw!r} is not a {type(default).__name__}"
        raise ParameterError(msg) from exc
    if check is not None and not check(value):
        msg = f"parameter {rospy.resolve_name(name)} = {raw!r} must be {what}"
        raise ParameterError(msg)
    return value


def run_node(name: str, make: Callable[[], object], spin: Callable[[object], None] | None = None) -> None:
    """Init the node ``name``, construct it with ``make()``, then spin (``spin(node)`` if given,
    else ``rospy.spin()``). A start-up problem of ours (a bad parameter, a missing model, a bad
    scenario) ends the node with one fatal line and exit code 1, not a traceback."""
    rospy.init_node(name)
    try:
        node = make()
    except FrictionWalkError as exc:
        rospy.logfatal("%s: %s", name, exc)
        raise SystemExit(1) from None
    if spin is not None:
        spin(node)
    else:
        rospy.spin()
