"""The one error a scenario raises: a value that cannot be simulated, named."""


class ScenarioError(ValueError):
    """A scenario value that cannot be simulated; the message names it."""


def require(condition: bool, message: str) -> None:
    """Raises ScenarioError(``message``) unless ``condition`` holds."""
    if not condition:
        raise ScenarioError(message)
