"""Shared helpers of the physics tests: two-body collisions measured step by step.

The stepping logic lives in :mod:`grainflow.verify` (``grainflow verify`` uses it too).
"""

from __future__ import annotations

from grainflow.verify import measure_collision

__all__ = ["measure_collision"]
