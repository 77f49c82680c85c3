"""The errors grainflow raises for bad input: each names the key, the value and the reason."""

from __future__ import annotations

from typing import Any


class ScenarioError(ValueError):
    """A scenario or API value is refused.

    Attributes:
        key: where the value sits, e.g. ``materials[0].density``.
        value: the offending value.
        reason: why it is refused.
    """

    def __init__(self, key: str, value: Any, reason: str) -> None:
        self.key = key
        self.value = value
        self.reason = reason
        super().__init__(f"{key} = {value!r}: {reason}")
