"""A summary item that is not defined for this scene."""


class DoesNotApply(Exception):
    """Raised by a summary item with the reason it is not defined here (said in the summary)."""
