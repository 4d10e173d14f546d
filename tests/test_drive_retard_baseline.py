"""The uniform-retard baseline: the smallest uniform spark retard (torque-based ECU) that meets a cycle NO limit,
found by bisection."""

from __future__ import annotations

import pytest

from pmodes import drive
from pmodes.drive.retard_baseline import uniform_retard_for_no_limit
from pmodes.vehicle import DriveCycle, load_cycle


@pytest.fixture(scope="module")
def udds_300():
    udds = load_cycle("udds")
    return DriveCycle("udds_300", udds.time_s[:301], udds.speed_mps[:301])


@pytest.fixture(scope="module")
def base_no_g(udds_300):
    return drive.simulate(udds_300, settings=drive.DriveSettings(torque_control="closed")).totals["no_g"]


def _no_g(cycle, retard_deg):
    settings = drive.DriveSettings(torque_control="closed", spark_offset_deg=-retard_deg)
    return drive.simulate(cycle, settings=settings).totals["no_g"]


def test_bisection_returns_the_smallest_retard_within_the_tolerance(udds_300, base_no_g):
    """The answer meets the limit, a retard one tolerance smaller does not, and the run count is the bisection's:
    the two bracket ends, then log2(20 deg / 0.5 deg) ~ 5.3 -> 6 halvings."""
    limit = 0.8 * base_no_g
    result = uniform_retard_for_no_limit(udds_300, limit, tolerance_deg=0.5)
    assert 0.0 < result.retard_deg <= 20.0 and result.no_g <= limit and result.no_limit_g == limit
    assert _no_g(udds_300, result.retard_deg - 0.5) > limit
    assert result.no_g == _no_g(udds_300, result.retard_deg)
    assert result.n_simulations == 2 + 6
    assert result.base_no_g == base_no_g and result.fuel_g > 0.0


def test_a_limit_the_base_calibration_meets_needs_no_retard(udds_300, base_no_g):
    result = uniform_retard_for_no_limit(udds_300, 1.01 * base_no_g)
    assert result.retard_deg == 0.0 and result.n_simulations == 1 and result.no_g == base_no_g


def test_a_limit_no_retard_can_meet_is_refused_naming_the_limit_and_the_no_at_full_retard(udds_300, base_no_g):
    with pytest.raises(ValueError, match=r"no_limit_g = 1e-06 is not allowed: no uniform retard within \[0, 20\] deg"):
        uniform_retard_for_no_limit(udds_300, 1e-6)


@pytest.mark.parametrize("kw, field", [({"no_limit_g": 0.0}, "no_limit_g"), ({"no_limit_g": -1.0}, "no_limit_g"),
                                       ({"no_limit_g": 1.0, "tolerance_deg": 0.0}, "tolerance_deg")])
def test_bad_arguments_are_refused(udds_300, kw, field):
    with pytest.raises(ValueError, match=f"{field} = .* is not allowed"):
        uniform_retard_for_no_limit(udds_300, **kw)
