"""The friction-aware against friction-blind suite (issue 20): randomized scenes (``scenes``)."""
