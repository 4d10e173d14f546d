"""Draw the engine-core trends of docs/physics.md §14 (NO vs phi, EGR, spark, humidity, compression ratio and intake
temperature; torque vs spark; CO vs phi) for the default 2 L engine at 2000 rpm, 50 kPa, into one PNG."""

from __future__ import annotations

import argparse

import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="figures/engine_trends.png")
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pmodes.engine import SI_2L_4CYL_PFI, air_mass_for_inlet_pressure, simulate
    from pmodes.thermo import ISO_OCTANE

    afr = ISO_OCTANE.stoichiometric_afr()
    p_in = 50e3

    def run(phi=1.0, **kw):
        air = air_mass_for_inlet_pressure(SI_2L_4CYL_PFI, p_in, kw.get("inlet_temperature_k", 298.15))
        kw.setdefault("spark_advance_deg_btdc", 16.0)
        return simulate(2000.0, air, np.asarray(phi) * air / afr, inlet_pressure_pa=p_in, **kw)

    fig, axes = plt.subplots(2, 4, figsize=(16, 7))
    phi = np.arange(0.7, 1.41, 0.025)
    r = run(phi)
    axes[0, 0].plot(phi, r["no_ppm"]); axes[0, 0].set(xlabel="equivalence ratio", ylabel="NO [ppm]")
    axes[1, 0].semilogy(phi, r["co_ppm"]); axes[1, 0].set(xlabel="equivalence ratio", ylabel="CO [ppm]")
    egr = np.linspace(0, 0.25, 11)
    axes[0, 1].plot(egr * 100, run(internal_egr_fraction=egr)["no_ppm"]); axes[0, 1].set(xlabel="internal EGR [%]", ylabel="NO [ppm]")
    spark = np.arange(0, 45, 1.0)
    r = run(spark_advance_deg_btdc=spark)
    axes[0, 2].plot(spark, r["no_ppm"]); axes[0, 2].set(xlabel="spark advance [deg BTDC]", ylabel="NO [ppm]")
    ax = axes[1, 2]
    ax.plot(r["ca50_deg_atdc"], r["brake_torque_nm"]); ax.set(xlabel="CA50 [deg ATDC]", ylabel="brake torque [N m]")
    ax.axvspan(8, 10, color="0.9")
    hum = np.linspace(0, 0.02, 9)
    axes[0, 3].plot(hum * 1e3, run(specific_humidity_kg_per_kg=hum)["no_ppm"]); axes[0, 3].set(xlabel="humidity [g/kg]", ylabel="NO [ppm]")
    rc = np.linspace(8.5, 12.5, 9)
    axes[1, 1].plot(rc, run(compression_ratio=rc)["no_ppm"]); axes[1, 1].set(xlabel="compression ratio", ylabel="NO [ppm]")
    t_in = np.linspace(263, 318, 9)
    axes[1, 3].plot(t_in, run(inlet_temperature_k=t_in)["no_ppm"]); axes[1, 3].set(xlabel="intake temperature [K]", ylabel="NO [ppm]")
    for a in axes.flat:
        a.grid(alpha=0.3)
    fig.suptitle("pMODES default 2.0 L SI engine, 2000 rpm, 50 kPa inlet, spark 16 deg BTDC unless swept")
    fig.tight_layout()
    import pathlib

    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
