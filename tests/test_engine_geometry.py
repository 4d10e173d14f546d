import math

import numpy as np
import pytest

from pmodes.engine import SI_2L_4CYL_PFI, EngineGeometry
from pmodes.engine.geometry import (
    cylinder_volume_derivative_m3_per_rad,
    cylinder_volume_m3,
    heat_transfer_area_m2,
)

G = SI_2L_4CYL_PFI


def test_default_engine_is_the_2_litre_four_cylinder_of_physics_md():
    assert G.n_cylinders == 4
    assert G.displacement_l == pytest.approx(1.998, abs=2e-3)


def test_volume_at_tdc_and_bdc_match_clearance_and_swept_volume():
    v_d = G.displacement_per_cylinder_m3
    v_c = v_d / (G.compression_ratio - 1.0)
    assert cylinder_volume_m3(0.0, G.bore_m, G.stroke_m, G.connecting_rod_m, G.compression_ratio) == pytest.approx(v_c)
    assert cylinder_volume_m3(math.pi, G.bore_m, G.stroke_m, G.connecting_rod_m, G.compression_ratio) == pytest.approx(v_c + v_d)


def test_analytic_volume_derivative_matches_finite_difference():
    h = 1e-6
    for theta in np.linspace(-3.0, 3.0, 13):
        numeric = (cylinder_volume_m3(theta + h, G.bore_m, G.stroke_m, G.connecting_rod_m, 10.5)
                   - cylinder_volume_m3(theta - h, G.bore_m, G.stroke_m, G.connecting_rod_m, 10.5)) / (2 * h)
        analytic = cylinder_volume_derivative_m3_per_rad(theta, G.bore_m, G.stroke_m, G.connecting_rod_m)
        assert analytic == pytest.approx(numeric, rel=1e-6, abs=1e-12)


def test_heat_transfer_area_grows_with_piston_travel():
    a_tdc = heat_transfer_area_m2(0.0, G.bore_m, G.stroke_m, G.connecting_rod_m, 10.5, G.head_area_factor)
    a_bdc = heat_transfer_area_m2(math.pi, G.bore_m, G.stroke_m, G.connecting_rod_m, 10.5, G.head_area_factor)
    assert a_bdc - a_tdc == pytest.approx(math.pi * G.bore_m * G.stroke_m, rel=1e-9)


def test_scaling_keeps_ratios_and_hits_the_displacement():
    big = G.scaled(3.6, 6)
    assert big.displacement_l == pytest.approx(3.6)
    assert big.n_cylinders == 6
    assert big.bore_m / big.stroke_m == pytest.approx(G.bore_m / G.stroke_m)
    assert big.connecting_rod_m / big.stroke_m == pytest.approx(G.connecting_rod_m / G.stroke_m)


@pytest.mark.parametrize("field,value", [("bore_m", -0.08), ("compression_ratio", 1.0), ("n_cylinders", 0)])
def test_bad_geometry_names_the_field(field, value):
    kwargs = {**G.__dict__, field: value}
    with pytest.raises(ValueError, match=field):
        EngineGeometry(**kwargs)
