"""Wall heat transfer: Woschni (SAE 670931) and Hohenberg (SAE 790825) correlations (docs/physics.md §7)."""

from __future__ import annotations

from pmodes.jit import njit

WOSCHNI_C1_CLOSED = 2.28  # compression, combustion and expansion, no swirl
WOSCHNI_C2_COMBUSTION_M_PER_S_K = 3.24e-3  # SI after ignition / DI diesel


@njit
def woschni_coefficient_w_per_m2_k(
    bore_m, pressure_pa, temperature_k, mean_piston_speed_m_per_s, displaced_volume_m3,
    reference_temperature_k, reference_pressure_pa, reference_volume_m3, motored_pressure_pa, burning,
):
    """Woschni h = 130 B^-0.2 p[bar]^0.8 T^-0.53 w^0.8 [W/(m^2 K)].

    w = C1 S_p + C2 (V_d T_r / (p_r V_r)) (p - p_mot), with the reference state at IVC and C2 = 0 before
    combustion starts (``burning`` False).
    """
    w = WOSCHNI_C1_CLOSED * mean_piston_speed_m_per_s
    if burning:
        w += (
            WOSCHNI_C2_COMBUSTION_M_PER_S_K
            * displaced_volume_m3 * reference_temperature_k / (reference_pressure_pa * reference_volume_m3)
            * max(pressure_pa - motored_pressure_pa, 0.0)
        )
    return 130.0 * bore_m**-0.2 * (pressure_pa * 1e-5) ** 0.8 * temperature_k**-0.53 * w**0.8


@njit
def hohenberg_coefficient_w_per_m2_k(volume_m3, pressure_pa, temperature_k, mean_piston_speed_m_per_s):
    """Hohenberg h = 130 V^-0.06 p[bar]^0.8 T^-0.4 (S_p + 1.4)^0.8 [W/(m^2 K)]."""
    return 130.0 * volume_m3**-0.06 * (pressure_pa * 1e-5) ** 0.8 * temperature_k**-0.4 * (
        mean_piston_speed_m_per_s + 1.4
    ) ** 0.8
