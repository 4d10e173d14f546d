"""Friction of a gasoline engine against its specific power (pmodes.drive.calibration.design_friction_factor).

The engine core's full-load peak pressure rises with the specific power of a row (the design load the bearings,
pistons and rings are sized to); Chen & Flynn's peak-pressure term (C1 = 0.005 bar per bar) sets the size of the
friction that load adds, which the fitted slope is checked against.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmodes.drive import calibration
from pmodes.drive.calibration import design_friction_factor, engine_for
from pmodes.drive.vehicles import engine_and_maps
from pmodes.engine.friction import CHEN_FLYNN_C1, barnes_moss_fmep_bar
from pmodes.thermo.fuel import ISO_OCTANE, N_DODECANE
from pmodes.vehicle import load_vehicle


def test_the_reference_design_and_a_row_without_specific_power_get_the_fitted_factor():
    reference = calibration.FRICTION_REFERENCE_SPECIFIC_POWER_KW_PER_L
    assert design_friction_factor(None) == calibration.FRICTION_FACTOR
    assert design_friction_factor(reference) == pytest.approx(calibration.FRICTION_FACTOR, abs=1e-4)
    assert engine_for(2.0, 4, False).friction_factor == calibration.FRICTION_FACTOR


def test_friction_rises_with_specific_power_and_stays_within_its_limits(monkeypatch):
    monkeypatch.setattr(calibration, "FRICTION_SPECIFIC_POWER_SLOPE", 1.0)
    factors = [design_friction_factor(p) for p in (44.0, 60.0, 80.0, 110.0, 143.0)]
    assert np.all(np.diff(factors) > 0.0)
    assert factors[-1] == pytest.approx(calibration.FRICTION_FACTOR * (1.0 + 63.0 / 80.0), abs=1e-4)
    low, high = calibration.FRICTION_SPECIFIC_POWER_LIMITS
    assert design_friction_factor(1.0) == pytest.approx(low * calibration.FRICTION_FACTOR, abs=1e-4)
    assert design_friction_factor(1000.0) == pytest.approx(high * calibration.FRICTION_FACTOR, abs=1e-4)


@pytest.mark.parametrize("value", [0.0, -5.0, math.nan, math.inf])
def test_a_bad_specific_power_is_refused_by_name(value):
    with pytest.raises(ValueError, match="specific_power_kw_per_l"):
        design_friction_factor(value)


def test_a_vehicle_engine_gets_the_friction_of_its_specific_power():
    amg = load_vehicle("epa22_C118E20DETC-Z2219_c0_742bbd")  # AMG CLA 45, 1.991 L, 285 kW: 143 kW/L
    engine, _ = engine_and_maps(amg, ISO_OCTANE)
    assert engine.friction_factor == design_friction_factor(amg.engine_specific_power_kw_per_l)
    diesel, _ = engine_and_maps(load_vehicle("fastsim215_db08"), N_DODECANE)  # Chen-Flynn, not scaled
    assert diesel.friction_factor == calibration.CI_FRICTION_FACTOR


def test_the_fitted_slope_is_the_size_of_chen_flynns_peak_pressure_term():
    # full-load peak pressure of the engine core (MBT spark) for the generic NA 2 L and the 143 kW/L AMG row
    def full_load_peak_pressure_bar(vehicle_id):
        vehicle = load_vehicle(vehicle_id)
        engine, maps = engine_and_maps(vehicle, ISO_OCTANE)
        out, *_ = calibration._mbt_run(engine, ISO_OCTANE, maps.rpm_grid, maps.inlet_pressure_pa[:, -1],
                                       np.ones(maps.rpm_grid.size), maps.turbocharged, 2.0)
        return float(np.nanmax(out["peak_pressure_bar"])), vehicle.engine_specific_power_kw_per_l

    p_na, kw_na = full_load_peak_pressure_bar("epa22_EN4T1M_c1_7a9e45")  # Civic 2.0 NA, 59 kW/L
    p_amg, kw_amg = full_load_peak_pressure_bar("epa22_C118E20DETC-Z2219_c0_742bbd")
    assert 60.0 < p_na < 90.0 and 130.0 < p_amg < 170.0  # AMG states > 158 bar for the M139
    chen_flynn_bar = CHEN_FLYNN_C1 * (p_amg - p_na)  # bar of FMEP per bar of peak pressure
    # the friction the fitted slope adds between the two designs, at 1,500 rpm
    model_bar = (design_friction_factor(kw_amg) - design_friction_factor(kw_na)) * barnes_moss_fmep_bar(1500.0)
    assert 0.5 * chen_flynn_bar <= model_bar <= 2.0 * chen_flynn_bar
