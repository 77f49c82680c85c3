"""grainflow: discrete element method (DEM) toolkit for granular matter.

The soft-sphere engine is written in Rust (``grainflow._core``); this package gives the
Python API (:class:`Simulation`), TOML scenarios (:mod:`grainflow.scenario`), output
formats (:mod:`grainflow.io`), plots and the ``grainflow`` command line.
"""

from grainflow._core import __version__
from grainflow.errors import ScenarioError
from grainflow.simulation import Simulation

__all__ = ["Simulation", "ScenarioError", "__version__"]
