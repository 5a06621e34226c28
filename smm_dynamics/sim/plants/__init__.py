"""Plants of the simulation engine (:mod:`smm_dynamics.sim.engine`).

* :mod:`~smm_dynamics.sim.plants.devices`: gimbal and wheel states and their coupling to the base;
* :mod:`~smm_dynamics.sim.plants.smm`: the SMM with its cluster and base wrench (:class:`SMMPlant`);
* :mod:`~smm_dynamics.sim.plants.satellite`: the rigid SGCMG satellite (Valk et al. 2018).
"""

from smm_dynamics.sim.plants.devices import DeviceModel, WheelTorque
from smm_dynamics.sim.plants.smm import SMMInput, SMMPlant

__all__ = ["DeviceModel", "SMMInput", "SMMPlant", "WheelTorque"]
