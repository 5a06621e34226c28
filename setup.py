"""Optional C extensions (metadata is in pyproject.toml): each is skipped, with a warning, where it cannot be built.

A machine without a C compiler still installs the package and runs the pure-Python paths, which are
the reference; the extensions make the same decisions and compute the same numbers faster (bit for
bit, except the GJM's sums of three products, which may round differently from BLAS: equal to
1e-12 relative, measured 1.6e-18 absolute on ur5_on_satellite). ``SMM_PURE=1`` forces the pure paths.
In a source tree: ``python setup.py build_ext --inplace``.
"""

import sys

from setuptools import Extension, setup

# -ffp-contract=off: no fused multiply-add, so floating-point results equal those of the Python reference
_FLAGS = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off"]  # MSVC does not contract by default


#: The buffer-protocol helpers that _native_gjm, _native_rk4 and _native_devices include (_native_checks does not).
_HEADER = "smm_dynamics/_native_buffers.h"


def _ext(name: str, source: str, include_dirs: tuple[str, ...] = ()) -> Extension:
    """One optional extension module from one C file (rebuilt when it or the shared header changes)."""
    return Extension(
        name, [source], include_dirs=list(include_dirs), depends=[_HEADER], extra_compile_args=_FLAGS, optional=True
    )


def _numpy_include() -> tuple[str, ...] | None:
    """The NumPy headers' folder (a build requirement in pyproject.toml), or None where NumPy is missing."""
    try:
        import numpy
    except ImportError:
        return None
    return (numpy.get_include(),)


_NUMPY = _numpy_include()
EXTENSIONS = [
    # argument checks and whole single calls (smm_dynamics/_checks.py): reads the arrays' fields (NumPy C API)
    *([_ext("smm_dynamics._native_checks", "smm_dynamics/_native_checks.c", _NUMPY)] if _NUMPY else []),
    # the momentum-constrained Jacobians' algebra after Pinocchio (smm_dynamics/jacobians/_accel.py)
    _ext("smm_dynamics.jacobians._native_gjm", "smm_dynamics/jacobians/_native_gjm.c"),
    # the element-wise vector arithmetic of the RK4 step (smm_dynamics/sim/engine.py)
    _ext("smm_dynamics.sim._native_rk4", "smm_dynamics/sim/_native_rk4.c"),
    # the devices' couple on the base at every RK4 stage (smm_dynamics/sim/plants/devices.py)
    _ext("smm_dynamics.sim.plants._native_devices", "smm_dynamics/sim/plants/_native_devices.c"),
]

setup(ext_modules=EXTENSIONS)
