"""Errors raised on bad input."""


class ParamError(ValueError):
    """A parameter or configuration value is unknown, of the wrong type, or out of range.

    The message names the field, the value and the allowed range.
    """
