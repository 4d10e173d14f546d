"""pMODES engine core: the closed SI or CI (diesel) cycle of one operating point, batched over points.

Public API: :func:`simulate` (arrays in, arrays out), :data:`OUTPUT_FIELDS`, the engine presets.
"""

from pmodes.engine.api import (
    OUTPUT_FIELDS,
    SimulationError,
    air_mass_for_inlet_pressure,
    simulate,
    simulate_trace,
)
from pmodes.engine.geometry import CI_2L_4CYL_CR, ENGINE_PRESETS, SI_2L_4CYL_PFI, EngineGeometry

__all__ = [
    "CI_2L_4CYL_CR",
    "ENGINE_PRESETS",
    "EngineGeometry",
    "OUTPUT_FIELDS",
    "SI_2L_4CYL_PFI",
    "SimulationError",
    "air_mass_for_inlet_pressure",
    "simulate",
    "simulate_trace",
]
