"""Which vehicle and which engine: the default vehicles, the drive model's vehicle defaults, the engine fuel.

Default vehicles
    :data:`DEFAULT_VEHICLE_ID`: the paper-protocol vehicle, a 2022 Honda Civic 5-door, 2.0 L naturally
    aspirated I4, 6-speed manual (EPA test car list row; a C-segment car of 1,474 kg test weight with
    hot-UDDS and HWFET measurements). :data:`DEFAULT_DIESEL_VEHICLE_ID`: a 2016 Audi A3 2.0 TDI (FASTSim
    row; 2.0 L four-cylinder turbodiesel, 112 kW, 6-speed automated manual), the passenger car of the
    bundled diesel rows.
Vehicle defaults (:func:`drive_vehicle`)
    Where a row does not give the driveline efficiency or the accessory load, the drive model uses those of
    current test cars (:func:`pmodes.vehicle.with_test_defaults`: per transmission class, and the accessory
    load; fitted on the calibration half of the fleet) instead of FASTSim's conservative defaults.
Engine and fuel
    A row whose ``fuel`` is ``diesel`` is driven with the diesel engine (the CI preset scaled to the row,
    :func:`pmodes.drive.calibration.engine_for`, always turbocharged) burning the n-dodecane surrogate
    (:data:`pmodes.thermo.N_DODECANE`), with the diesel ECU; a gasoline row with the SI engine burning
    iso-octane. Turbocharged gasoline rows (``Vehicle.is_turbocharged``, inferred from the specific power
    when the row does not say) get a boost map sized to the rated power (:func:`engine_and_maps`). A
    naturally aspirated row of a known Atkinson/Miller engine family gets that family's compression ratio
    and late intake-valve closing (:func:`pmodes.drive.calibration.engine_family`). A gasoline engine's
    friction rises with its specific power (:func:`pmodes.drive.calibration.design_friction_factor`).
"""

from __future__ import annotations

from pmodes.drive.calibration import calibrate, engine_family, engine_for
from pmodes.drive.maps import EcuMaps
from pmodes.engine import EngineGeometry
from pmodes.thermo.fuel import ISO_OCTANE, N_DODECANE, Fuel
from pmodes.vehicle import Vehicle, load_vehicle, with_test_defaults

__all__ = ["DEFAULT_VEHICLE_ID", "DEFAULT_DIESEL_VEHICLE_ID", "default_vehicle", "drive_vehicle", "vehicle_fuel",
           "engine_and_maps"]

DEFAULT_VEHICLE_ID = "epa22_EN4T1M_c1_7a9e45"
DEFAULT_DIESEL_VEHICLE_ID = "fastsim215_db08"


def default_vehicle(fuel: str = "gasoline") -> Vehicle:
    """The paper-protocol vehicle (:data:`DEFAULT_VEHICLE_ID`, a 2.0 L NA four-cylinder C-segment car), or
    with ``fuel="diesel"`` the default diesel vehicle (:data:`DEFAULT_DIESEL_VEHICLE_ID`)."""
    if fuel == "diesel":
        return load_vehicle(DEFAULT_DIESEL_VEHICLE_ID)
    if fuel != "gasoline":
        raise ValueError(f"fuel = {fuel!r} is not allowed: expected 'gasoline' or 'diesel'")
    return load_vehicle(DEFAULT_VEHICLE_ID)


def drive_vehicle(vehicle: Vehicle) -> Vehicle:
    """The vehicle with the drive model's defaults for derived driveline efficiency and accessory load
    (:func:`pmodes.vehicle.with_test_defaults`)."""
    return with_test_defaults(vehicle)


def vehicle_fuel(vehicle: Vehicle) -> Fuel:
    """The engine fuel of a vehicle row: iso-octane (gasoline) or the n-dodecane diesel surrogate."""
    return N_DODECANE if vehicle.fuel == "diesel" else ISO_OCTANE


def engine_and_maps(vehicle: Vehicle, fuel: Fuel) -> tuple[EngineGeometry, EcuMaps]:
    """The engine of a vehicle row and its calibrated ECU maps (module docstring, "Engine and fuel")."""
    if vehicle.fuel not in ("gasoline", "diesel"):
        raise ValueError(f"vehicle {vehicle.vehicle_id!r}: field 'fuel' = {vehicle.fuel!r}: expected gasoline (SI) "
                         "or diesel (CI)")
    combustion = "ci" if vehicle.fuel == "diesel" else "si"
    family = None if combustion == "ci" else engine_family(
        vehicle.make, vehicle.model_year, vehicle.engine_displacement_l, vehicle.engine_max_power_kw,
        vehicle.is_turbocharged)
    engine = engine_for(vehicle.engine_displacement_l, vehicle.engine_cylinders, vehicle.is_turbocharged, combustion,
                        family, specific_power_kw_per_l=vehicle.engine_specific_power_kw_per_l)
    maps = calibrate(engine, fuel, vehicle.is_turbocharged,
                     vehicle.engine_max_power_kw if vehicle.is_turbocharged else None)
    return engine, maps
