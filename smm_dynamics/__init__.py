"""smm_dynamics: satellite-mounted manipulators on Pinocchio."""

from smm_dynamics.exceptions import SMMError

__version__ = "0.1.0"

__all__ = ["SMMError", "__version__"]
