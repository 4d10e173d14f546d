"""Torque-based ECU (``DriveSettings.torque_control = "closed"``): the inlet pressure that delivers the demand.

A production torque-structure ECU turns the driver's brake-torque demand into a charge (air) target using its
model of the engine, so that spark offsets, EGR, ambient or a changed calibration do not change the delivered
torque (they change the air, the fuel and the emissions instead). Here the model is the engine itself: per
second, the inlet pressure p_in (throttle, or boost) is solved for T_brake(p_in) = T_demand with a few
secant steps, every second at once (:func:`next_inlet_pressure_pa`), each pass re-running the whole drive in
time order (:func:`pmodes.drive.transient.run_in_sequence`), so the residual gas state of every second is that
of the seconds before it *in the same pass*, and the last pass is one consistent run
(:func:`pmodes.drive.simulation.simulate`, step 8).

Step
    p_k+1 = clip(p_k + (T* - T_k) / s_k, p_min, p_max(N)). The first slope is the analytic one,
    s = T_gross / p_in + V_d / (4 pi): the gross indicated torque is about proportional to the trapped air, i.e.
    to p_in (speed-density), and a higher p_in shrinks the pumping loop (pmep ~ p_exh - p_in) one for one.
    Later steps use the secant (T_k - T_k-1) / (p_k - p_k-1) of the same second, where it lies within
    :data:`SECANT_SLOPE_RANGE` of the analytic slope (a smaller or larger one comes from a step too small to
    measure, a saturated bound, or the EGR/enrichment breakpoints of the maps; the analytic slope is then used).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["next_inlet_pressure_pa", "analytic_torque_slope_nm_per_pa", "TORQUE_CONTROL_ITERATIONS",
           "TORQUE_TOLERANCE", "SECANT_SLOPE_RANGE"]

#: Secant steps at most (each one re-runs the drive in time order); 5 engine passes in all.
TORQUE_CONTROL_ITERATIONS = 4
#: Stop early when every controlled, unsaturated second is within this relative torque error [-].
TORQUE_TOLERANCE = 1.0e-3
#: Accepted secant slopes, as a multiple of the analytic slope (module docstring).
SECANT_SLOPE_RANGE = (0.25, 4.0)
#: Below this pressure step [Pa] the secant is not trusted.
_MIN_SECANT_STEP_PA = 1.0


def analytic_torque_slope_nm_per_pa(gross_indicated_torque_nm, inlet_pressure_pa, displacement_m3):
    """dT_brake/dp_in estimate [N m/Pa]: T_gross / p_in + V_d / (4 pi) (four-stroke; module docstring)."""
    gross = np.maximum(np.asarray(gross_indicated_torque_nm, dtype=float), 0.0)
    return gross / np.asarray(inlet_pressure_pa, dtype=float) + displacement_m3 / (4.0 * math.pi)


def next_inlet_pressure_pa(inlet_pressure_pa, brake_torque_nm, target_torque_nm, analytic_slope_nm_per_pa,
                           low_pa, high_pa, previous_pressure_pa=None, previous_torque_nm=None):
    """One secant step on the inlet pressure of every second towards its brake-torque target [Pa].

    Parameters
    ----------
    inlet_pressure_pa, brake_torque_nm : arrays
        This pass's inlet pressure [Pa] and the brake torque it gave [N m].
    target_torque_nm : array
        Brake-torque target [N m].
    analytic_slope_nm_per_pa : array
        :func:`analytic_torque_slope_nm_per_pa` at this pass.
    low_pa, high_pa : arrays
        Bounds of the inlet pressure (closed throttle, full load) [Pa].
    previous_pressure_pa, previous_torque_nm : arrays or None
        The pass before (None on the first step: analytic slope).
    """
    p = np.asarray(inlet_pressure_pa, dtype=float)
    torque = np.asarray(brake_torque_nm, dtype=float)
    slope = np.asarray(analytic_slope_nm_per_pa, dtype=float)
    if previous_pressure_pa is not None:
        dp = p - np.asarray(previous_pressure_pa, dtype=float)
        measured = np.abs(dp) > _MIN_SECANT_STEP_PA
        with np.errstate(divide="ignore", invalid="ignore"):
            secant = np.where(measured, (torque - np.asarray(previous_torque_nm, dtype=float)) / dp, np.nan)
        low, high = SECANT_SLOPE_RANGE
        trusted = measured & (secant >= low * slope) & (secant <= high * slope)
        slope = np.where(trusted, secant, slope)
    return np.clip(p + (np.asarray(target_torque_nm, dtype=float) - torque) / slope, low_pa, high_pa)
