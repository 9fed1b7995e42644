"""mbd from Python: check models, load them and simulate them.

>>> import mbd
>>> pump = mbd.Model.compiled("maglev_pump")
>>> run = pump.simulate(0.1, dt_out=1e-3)
>>> run["t"].shape, run["outputs"].shape
"""

from ._mbd import (
    Diagnostic,
    MbdError,
    Model,
    ModelError,
    SimulationError,
    check,
    compiled_models,
)

__all__ = [
    "Diagnostic",
    "MbdError",
    "Model",
    "ModelError",
    "SimulationError",
    "check",
    "compiled_models",
]
