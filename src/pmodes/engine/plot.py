"""Crank-angle plots of one simulated cycle (matplotlib, headless)."""

from __future__ import annotations

import numpy as np


def plot_cycle(trace: dict, outputs: dict, path: str) -> None:
    """Draw pressure, zone temperatures and the apparent heat-release rate against crank angle into ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    theta = trace["theta_deg_atdc"]
    fig, axes = plt.subplots(3, 1, figsize=(7, 9), sharex=True)
    axes[0].plot(theta, trace["pressure_pa"] * 1e-5, color="k")
    axes[0].set_ylabel("pressure [bar]")
    axes[0].set_title(
        f"IMEPn {outputs['imep_net_bar']:.2f} bar, NO {outputs['no_ppm']:.0f} ppm, CA50 {outputs['ca50_deg_atdc']:.1f} deg"
    )
    axes[1].plot(theta, trace["mean_temperature_k"], label="mean")
    axes[1].plot(theta, trace["unburned_temperature_k"], label="unburned")
    axes[1].plot(theta, trace["burned_temperature_k"], label="burned (zone)")
    axes[1].plot(theta, trace["hottest_element_temperature_k"], ":", label="first-burned element")
    axes[1].set_ylabel("temperature [K]")
    axes[1].legend(loc="upper right", fontsize=8)
    xb = trace["burned_fraction"]
    rate = np.gradient(xb, theta) * outputs["fuel_energy_j"]
    axes[2].plot(theta, rate, color="tab:red")
    axes[2].set_ylabel("heat release [J/deg]")
    axes[2].set_xlabel("crank angle [deg ATDC]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
