"""The one error type of the model layer: a message that fits on one line."""


class ModelError(ValueError):
    """A request the models cannot honour (unknown effect, bad parameter, unstable request)."""
