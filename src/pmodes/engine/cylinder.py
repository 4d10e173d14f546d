"""The cylinder of one operating point: geometry, volumes and speeds every stage of the cycle shares.

- Displaced volume V_d = pi/4 B^2 S, clearance volume V_c = V_d/(r_c - 1) (Heywood eqs. 2.4, 2.6).
- Crank speed omega = 2 pi N/60 and mean piston speed S_p = 2 S N/60 (Heywood eq. 2.2).
- Woschni gas velocity with swirl (docs/physics.md §7): C1 = 2.28 + 0.308 v_swirl/S_p, v_swirl = R_s omega B/2, so the
  C1 S_p term of :func:`pmodes.engine.heat_transfer.woschni_coefficient_w_per_m2_k` gets the speed
  S_p (1 + 0.308 R_s pi B/(2 S)/2.28).
"""

from __future__ import annotations

import math
from collections import namedtuple

from pmodes.engine.fields import (
    INP_COMPRESSION_RATIO,
    INP_RPM,
    INP_WALL_TEMPERATURE_K,
    PAR_BORE_M,
    PAR_CONNECTING_ROD_M,
    PAR_HEAD_AREA_FACTOR,
    PAR_STROKE_M,
    PAR_SWIRL_RATIO,
)
from pmodes.engine.heat_transfer import WOSCHNI_C1_CLOSED
from pmodes.jit import njit, njit_inline

Cylinder = namedtuple("Cylinder", (
    "bore_m",
    "stroke_m",
    "rod_m",
    "compression_ratio",
    "head_area_factor",
    "displaced_m3",
    "clearance_m3",
    "omega_rad_s",
    "mean_piston_speed_m_per_s",
    "woschni_speed_m_per_s",  # the mean piston speed scaled for swirl
    "wall_temperature_k",
))


@njit_inline
def cylinder_of_point(inputs, params):
    """The :data:`Cylinder` of one operating point (``inputs``: INPUT_FIELDS, ``params``: PARAM_FIELDS)."""
    rpm = inputs[INP_RPM]
    r_c = inputs[INP_COMPRESSION_RATIO]
    bore = params[PAR_BORE_M]
    stroke = params[PAR_STROKE_M]
    omega_rad_s = 2.0 * math.pi * rpm / 60.0
    mean_piston_speed = 2.0 * stroke * rpm / 60.0
    swirl_factor = 1.0 + 0.308 * params[PAR_SWIRL_RATIO] * math.pi * bore / (2.0 * stroke) / WOSCHNI_C1_CLOSED
    v_d = 0.25 * math.pi * bore * bore * stroke
    v_c = v_d / (r_c - 1.0)
    return Cylinder(
        bore_m=bore,
        stroke_m=stroke,
        rod_m=params[PAR_CONNECTING_ROD_M],
        compression_ratio=r_c,
        head_area_factor=params[PAR_HEAD_AREA_FACTOR],
        displaced_m3=v_d,
        clearance_m3=v_c,
        omega_rad_s=omega_rad_s,
        mean_piston_speed_m_per_s=mean_piston_speed,
        woschni_speed_m_per_s=mean_piston_speed * swirl_factor,
        wall_temperature_k=inputs[INP_WALL_TEMPERATURE_K],
    )
