"""Optional C extensions (metadata is in pyproject.toml): each is skipped, with a warning, where it cannot be built.

A machine without a C compiler still installs the package and runs the pure-Python paths, which are
the reference; the extensions compute the same numbers faster. In a source tree:
``python setup.py build_ext --inplace``.
"""

import sys

from setuptools import Extension, setup

# -ffp-contract=off: no fused multiply-add, so floating-point results equal those of the Python reference
_FLAGS = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off"]  # MSVC does not contract by default

EXTENSIONS = [
    # the element-wise vector arithmetic of the RK4 step (smm_dynamics/sim/engine.py)
    Extension(
        "smm_dynamics.sim._native_rk4",
        ["smm_dynamics/sim/_native_rk4.c"],
        extra_compile_args=_FLAGS,
        optional=True,
    ),
    # the devices' couple on the base at every RK4 stage (smm_dynamics/sim/plants/devices.py)
    Extension(
        "smm_dynamics.sim.plants._native_devices",
        ["smm_dynamics/sim/plants/_native_devices.c"],
        extra_compile_args=_FLAGS,
        optional=True,
    ),
]

setup(ext_modules=EXTENSIONS)
