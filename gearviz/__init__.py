"""gearviz: an interactive lab for spur-gear pitting diagnostics (see README.md and docs/model.md)."""

from .api import Simulation, simulate
from .errors import InputError

__all__ = ["simulate", "Simulation", "InputError"]
__version__ = "0.1.0"
