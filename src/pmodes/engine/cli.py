"""``python -m pmodes cycle``: simulate one engine operating point and print its outputs."""

from __future__ import annotations

import json
import math
import sys


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("cycle", help="simulate one closed engine cycle (one operating point)")
    p.set_defaults(handler=run)
    p.add_argument("--rpm", type=float, required=True, help="engine speed [rev/min]")
    p.add_argument("--air-mass-mg", type=float, help="trapped dry air per cylinder per cycle [mg] "
                   "(default: from --inlet-pressure-kpa at 90 %% volumetric efficiency)")
    p.add_argument("--inlet-pressure-kpa", type=float, default=101.325, help="intake manifold pressure [kPa]")
    p.add_argument("--inlet-temperature-k", type=float, default=298.15, help="intake manifold temperature [K]")
    fuel = p.add_mutually_exclusive_group()
    fuel.add_argument("--fuel-mass-mg", type=float, help="fuel per cylinder per cycle [mg] (0 = motoring)")
    fuel.add_argument("--phi", type=float, default=1.0, help="equivalence ratio (default 1.0)")
    p.add_argument("--specific-humidity-g-per-kg", type=float, default=0.0, help="water per dry air [g/kg]")
    p.add_argument("--internal-egr-fraction", type=float, default=0.03,
                   help="internal EGR from valve timing, mass fraction (the clearance residual is added)")
    p.add_argument("--residual-temperature-k", type=float, default=1000.0, help="residual gas temperature [K]")
    p.add_argument("--spark-advance-deg", type=float, help="spark timing [deg BTDC] (SI engines; default 25)")
    p.add_argument("--injection-timing-deg", type=float, help="start of injection [deg BTDC] (diesel engines such "
                   "as --engine ci-2.0L-4cyl-common-rail, which burn the n-dodecane surrogate; default 6)")
    p.add_argument("--compression-ratio", type=float, help="compression ratio (default: the engine's)")
    p.add_argument("--wall-temperature-k", type=float, help="cylinder wall temperature [K]")
    p.add_argument("--engine", default="si-2.0L-4cyl-pfi", help="engine preset name (si-2.0L-4cyl-pfi, "
                   "ci-2.0L-4cyl-common-rail)")
    p.add_argument("--displacement-l", type=float, help="scale the preset to this displacement [L]")
    p.add_argument("--cylinders", type=int, help="scale the preset to this cylinder count")
    p.add_argument("--step-deg", type=float, default=1.0, help="crank-angle step [deg]")
    p.add_argument("--json", action="store_true", help="print the outputs as one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="draw pressure, temperatures and heat release vs crank angle")


def run(args) -> int:
    from pmodes.engine import ENGINE_PRESETS, air_mass_for_inlet_pressure, simulate_trace
    from pmodes.thermo.fuel import ISO_OCTANE, N_DODECANE

    if args.engine not in ENGINE_PRESETS:
        raise SystemExit(f"--engine {args.engine!r} is unknown; choose one of {sorted(ENGINE_PRESETS)}")
    engine = ENGINE_PRESETS[args.engine]
    fuel = N_DODECANE if engine.combustion == "ci" else ISO_OCTANE
    if args.displacement_l is not None or args.cylinders is not None:
        engine = engine.scaled(args.displacement_l or engine.displacement_l, args.cylinders)
    p_in = args.inlet_pressure_kpa * 1e3
    if args.air_mass_mg is not None:
        air_mass = args.air_mass_mg * 1e-6
    else:
        air_mass = float(air_mass_for_inlet_pressure(engine, p_in, args.inlet_temperature_k))
    if args.fuel_mass_mg is not None:
        fuel_mass = args.fuel_mass_mg * 1e-6
    else:
        fuel_mass = args.phi * air_mass / fuel.stoichiometric_afr()
    try:
        outputs, trace = simulate_trace(
            rpm=args.rpm,
            air_mass_kg=air_mass,
            fuel_mass_kg=fuel_mass,
            specific_humidity_kg_per_kg=args.specific_humidity_g_per_kg * 1e-3,
            internal_egr_fraction=args.internal_egr_fraction,
            inlet_pressure_pa=p_in,
            inlet_temperature_k=args.inlet_temperature_k,
            spark_advance_deg_btdc=args.spark_advance_deg,
            injection_timing_deg_btdc=args.injection_timing_deg,
            compression_ratio=args.compression_ratio if args.compression_ratio is not None else engine.compression_ratio,
            wall_temperature_k=args.wall_temperature_k if args.wall_temperature_k is not None else engine.wall_temperature_k,
            residual_temperature_k=args.residual_temperature_k,
            engine=engine,
            fuel=fuel,
            step_deg=args.step_deg,
        )
    except ValueError as exc:
        print(f"pmodes cycle: {exc}", file=sys.stderr)
        return 2
    if args.plot:
        from pmodes.engine.plot import plot_cycle

        plot_cycle(trace, outputs, args.plot)
    if args.json:
        print(json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in outputs.items()}))
    else:
        width = max(len(k) for k in outputs)
        print(f"pMODES cycle: {engine.name}, {args.rpm:g} rpm, air {air_mass * 1e6:.2f} mg, fuel {fuel_mass * 1e6:.3f} mg")
        for key, value in outputs.items():
            print(f"  {key:<{width}}  {value:12.5g}")
    return 0
