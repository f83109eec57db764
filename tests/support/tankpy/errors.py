"""The one exception the helpers raise for an expectation not met."""


class Failed(Exception):
    """A process that did not start or stop, a refused command, a wait past its deadline: the message says what,
    and where the logs are."""
