"""The uniform-retard baseline of a NO calibration: the smallest spark retard everywhere that meets a cycle NO limit.

Before a calibration moves spark and EGR cell by cell (:mod:`pmodes.drive.calibration_tables`), the simple
answer to a NO limit is to retard the spark by one amount at every operating point: later combustion lowers
the peak burned-gas temperature and so the Zeldovich NO, at a fuel cost. With the torque-based ECU
(``torque_control = "closed"``) the vehicle still gets its torque, so the cost shows as fuel, not as a slower
car. :func:`uniform_retard_for_no_limit` finds that retard by bisection on the cycle NO [g], which falls
monotonically with retard (docs/physics.md §14: NO falls with retarded spark); a better calibration has to beat
its fuel at the same NO.

Bisection
    Bracket [0, r_max] deg of retard, r_max = 20 deg + the settings' own spark offset (the offset stays within
    DriveSettings' [-20, 20] deg); one run at 0 (met: retard 0), one at r_max (not met: refused, naming the NO
    there), then halving until the bracket is at most ``tolerance_deg`` wide. The answer is the bracket's upper
    end (it meets the limit; the lower end does not), with that run's fuel and NO.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from pmodes.drive.settings import DriveSettings
from pmodes.drive.simulation import simulate
from pmodes.engine.api import check_number

__all__ = ["UniformRetard", "uniform_retard_for_no_limit"]


@dataclass(frozen=True)
class UniformRetard:
    """The uniform-retard baseline of one (cycle, vehicle, NO limit).

    Attributes
    ----------
    retard_deg : the smallest uniform spark retard found [deg] (spark offset = the settings' offset - retard)
    fuel_g, no_g : the cycle fuel and NO of the run at that retard [g]
    no_limit_g : the limit it meets [g]
    n_simulations : drive-cycle runs the bisection took
    base_fuel_g, base_no_g : the run without retard [g]
    """

    retard_deg: float
    fuel_g: float
    no_g: float
    no_limit_g: float
    n_simulations: int
    base_fuel_g: float
    base_no_g: float


def uniform_retard_for_no_limit(cycle, no_limit_g: float, vehicle=None, *, settings: DriveSettings | None = None,
                                tolerance_deg: float = 0.25, step_deg: float = 1.0) -> UniformRetard:
    """The smallest uniform spark retard whose cycle NO [g] is at most ``no_limit_g`` (module docstring).

    Parameters
    ----------
    cycle : DriveCycle
        The drive cycle (a vehicle run; the torque-based ECU needs a torque demand).
    no_limit_g : float
        Cycle NO limit [g], > 0.
    vehicle : Vehicle, optional
        Default :func:`pmodes.drive.default_vehicle`.
    settings : DriveSettings, optional
        Everything else of the runs (default nominal); ``torque_control`` is set to ``"closed"`` and the retard
        is taken off its ``spark_offset_deg``.
    tolerance_deg : float
        Width of the final bracket [deg], in [0.01, 5].
    step_deg : float
        Crank-angle step of the engine core [deg].
    """
    check_number("no_limit_g", no_limit_g, 1e-12, float("inf"), "expected a cycle NO limit in g > 0")
    check_number("tolerance_deg", tolerance_deg, 0.01, 5.0, "expected a bracket width in [0.01, 5] deg")
    base = replace(DriveSettings() if settings is None else settings, torque_control="closed")
    runs = []

    def run(retard_deg):
        totals = simulate(cycle, vehicle, replace(base, spark_offset_deg=base.spark_offset_deg - retard_deg),
                          step_deg=step_deg).totals
        runs.append(retard_deg)
        return float(totals["fuel_kg"]) * 1e3, float(totals["no_g"])

    base_fuel, base_no = run(0.0)

    def answer(retard_deg, fuel_g, no_g):
        return UniformRetard(retard_deg, fuel_g, no_g, float(no_limit_g), len(runs), base_fuel, base_no)

    if base_no <= no_limit_g:
        return answer(0.0, base_fuel, base_no)
    high = base.spark_offset_deg + 20.0
    high_fuel, high_no = run(high)
    if high_no > no_limit_g:
        raise ValueError(f"no_limit_g = {no_limit_g!r} is not allowed: no uniform retard within [0, {high:g}] deg "
                         f"meets it (cycle NO {base_no:.4g} g without retard, {high_no:.4g} g at {high:g} deg)")
    low = 0.0
    while high - low > tolerance_deg:
        mid = 0.5 * (low + high)
        fuel_g, no_g = run(mid)
        if no_g <= no_limit_g:
            high, high_fuel, high_no = mid, fuel_g, no_g
        else:
            low = mid
    return answer(high, high_fuel, high_no)
