"""pmodes.thermo: NASA-7 species data, ideal-gas mixture properties, chemical equilibrium, flame temperature.

Modules: :mod:`~pmodes.thermo.species` (species order, element matrix, constants, embedded GRI-Mech 3.0 data),
:mod:`~pmodes.thermo.fuel` (fuels), :mod:`~pmodes.thermo.nasa7` (property kernels),
:mod:`~pmodes.thermo.equilibrium` (equilibrium kernels), :mod:`~pmodes.thermo.flame` (adiabatic flame),
:mod:`~pmodes.thermo.mixture` (Python-level mixture properties), :mod:`~pmodes.thermo.humidity` (moist air:
saturation pressure, water mole fraction, specific humidity). Cantera is never imported.

Note: the package attribute ``pmodes.thermo.equilibrium`` is the *function*; import kernels with
``from pmodes.thermo.equilibrium import equilibrium_kernel, equilibrium_track, new_state`` (the import system
finds the submodule by its dotted name).
"""

from pmodes.thermo.equilibrium import FREEZE_TEMPERATURE_K, EquilibriumError, equilibrium
from pmodes.thermo.flame import adiabatic_flame_temperature, reactant_moles
from pmodes.thermo.fuel import ETHANOL, ISO_OCTANE, N_DODECANE, Fuel
from pmodes.thermo.humidity import saturation_pressure_pa, specific_humidity_kg_per_kg, water_mole_fraction
from pmodes.thermo.mixture import mixture_properties
from pmodes.thermo.species import SPECIES, species_table

__all__ = [
    "ETHANOL",
    "FREEZE_TEMPERATURE_K",
    "ISO_OCTANE",
    "N_DODECANE",
    "SPECIES",
    "EquilibriumError",
    "Fuel",
    "adiabatic_flame_temperature",
    "equilibrium",
    "mixture_properties",
    "reactant_moles",
    "saturation_pressure_pa",
    "species_table",
    "specific_humidity_kg_per_kg",
    "water_mole_fraction",
]
