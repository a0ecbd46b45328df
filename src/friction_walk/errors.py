"""The root of this library's errors: every module raises its own subclass, with a one-line
message a person can act on, so that command-line tools and nodes can report it without a
traceback."""


class FrictionWalkError(ValueError):
    """Base class of the errors raised by friction_walk for bad input or impossible requests."""
