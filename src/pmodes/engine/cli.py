"""``python -m pmodes cycle``: simulate one engine operating point and print its outputs.

Every numeric option is checked before the simulation: a bad one prints one line naming the option, its value
and what is allowed (``pmodes cycle: --inlet-pressure-kpa 0 is not allowed: 5 to 500 kPa``) and exits with
status 2; so does an unknown ``--engine`` or an operating point the engine core cannot converge.
"""

from __future__ import annotations

import json
import math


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
    p.add_argument("--cylinders", type=float, help="scale the preset to this cylinder count")
    p.add_argument("--step-deg", type=float, default=1.0, help="crank-angle step [deg]")
    p.add_argument("--json", action="store_true", help="print the outputs as one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="draw pressure, temperatures and heat release vs crank angle")


#: Flags checked against the engine core's input limits: (flag, argument, kernel input, SI per flag unit, unit).
INPUT_FLAGS = (
    ("--rpm", "rpm", "rpm", 1.0, "rpm"),
    ("--inlet-pressure-kpa", "inlet_pressure_kpa", "inlet_pressure_pa", 1e3, "kPa"),
    ("--inlet-temperature-k", "inlet_temperature_k", "inlet_temperature_k", 1.0, "K"),
    ("--specific-humidity-g-per-kg", "specific_humidity_g_per_kg", "specific_humidity_kg_per_kg", 1e-3, "g/kg"),
    ("--internal-egr-fraction", "internal_egr_fraction", "internal_egr_fraction", 1.0, ""),
    ("--residual-temperature-k", "residual_temperature_k", "residual_temperature_k", 1.0, "K"),
    ("--spark-advance-deg", "spark_advance_deg", "spark_advance_deg_btdc", 1.0, "deg BTDC"),
    ("--compression-ratio", "compression_ratio", "compression_ratio", 1.0, ""),
    ("--wall-temperature-k", "wall_temperature_k", "wall_temperature_k", 1.0, "K"),
)


def run(args) -> int:
    from pmodes.cli import USER_ERRORS, report_user_errors
    from pmodes.engine import SimulationError

    return report_user_errors("cycle", _run, args, USER_ERRORS + (SimulationError,))


def _engine(args):
    """The preset, scaled when --displacement-l or --cylinders is given."""
    from pmodes.engine import ENGINE_PRESETS
    from pmodes.engine.api import not_allowed
    from pmodes.engine.geometry import cylinders_allowed, cylinders_ok, displacement_allowed, displacement_ok

    if args.engine not in ENGINE_PRESETS:
        raise KeyError(f"--engine {args.engine!r} is unknown; choose one of {sorted(ENGINE_PRESETS)}")
    engine = ENGINE_PRESETS[args.engine]
    if args.displacement_l is None and args.cylinders is None:
        return engine
    if args.cylinders is not None and not cylinders_ok(args.cylinders):
        raise not_allowed("--cylinders", args.cylinders, cylinders_allowed())
    n_cyl = engine.n_cylinders if args.cylinders is None else int(args.cylinders)
    displacement = engine.displacement_l if args.displacement_l is None else args.displacement_l
    if not displacement_ok(displacement, n_cyl):
        raise not_allowed("--displacement-l", displacement, displacement_allowed(n_cyl))
    return engine.scaled(displacement, n_cyl)


def _timing(args, engine) -> None:
    """Spark advance (SI) or start of injection (CI): only the engine's own flag is allowed."""
    from pmodes.engine.api import CI_TIMING_LIMITS_DEG, check_number

    if engine.combustion == "ci":
        if args.spark_advance_deg is not None:
            raise ValueError(f"--spark-advance-deg is not allowed for the diesel engine {engine.name!r}: give "
                             "--injection-timing-deg")
        if args.injection_timing_deg is not None:
            low, high = CI_TIMING_LIMITS_DEG
            check_number("--injection-timing-deg", args.injection_timing_deg, low, high,
                         f"{low:g} to {high:g} deg BTDC")
    elif args.injection_timing_deg is not None:
        raise ValueError(f"--injection-timing-deg is not allowed for the spark-ignition engine {engine.name!r}: "
                         "give --spark-advance-deg")


def _charge(args, engine, fuel) -> tuple[float, float]:
    """Trapped air and fuel per cylinder per cycle [kg] from --air-mass-mg or the inlet state, and --fuel-mass-mg
    or --phi."""
    from pmodes.engine import air_mass_for_inlet_pressure
    from pmodes.engine.api import check_number, max_air_mass_kg, max_air_mass_text, not_allowed, phi_limits

    if args.air_mass_mg is not None:
        air_max_mg = max_air_mass_kg(engine) * 1e6
        if not 0.0 < args.air_mass_mg <= air_max_mg:
            raise not_allowed("--air-mass-mg", args.air_mass_mg, max_air_mass_text(engine, "mg", 1e-6))
        air_mass = args.air_mass_mg * 1e-6
    else:
        air_mass = float(air_mass_for_inlet_pressure(engine, args.inlet_pressure_kpa * 1e3, args.inlet_temperature_k))
    phi_min, phi_max = phi_limits(engine)
    if args.fuel_mass_mg is not None:
        check_number("--fuel-mass-mg", args.fuel_mass_mg, 0.0, math.inf, "a mass >= 0 (0 = motoring)")
        fuel_mass = args.fuel_mass_mg * 1e-6
        phi = fuel_mass / air_mass * fuel.stoichiometric_afr()
        if fuel_mass > 0.0 and not phi_min <= phi <= phi_max:
            raise not_allowed("--fuel-mass-mg", args.fuel_mass_mg, f"a fuel mass for {phi_min:g} <= phi <= "
                              f"{phi_max:g} with {air_mass * 1e6:.4g} mg of air (here phi = {phi:.3g}), or 0 for "
                              "motoring")
    else:
        if not (args.phi == 0.0 or phi_min <= args.phi <= phi_max):
            raise not_allowed("--phi", args.phi, f"{phi_min:g}-{phi_max:g} ({engine.combustion.upper()} engine), "
                              "or 0 for motoring")
        fuel_mass = args.phi * air_mass / fuel.stoichiometric_afr()
    return air_mass, fuel_mass


def _run(args) -> int:
    from pmodes.engine import simulate_trace
    from pmodes.engine.api import STEP_DEG_RANGE, check_input, check_number
    from pmodes.thermo.fuel import ISO_OCTANE, N_DODECANE

    for flag, name, input_name, scale, unit in INPUT_FLAGS:
        if getattr(args, name) is not None:
            check_input(flag, getattr(args, name), input_name, scale, unit)
    check_number("--step-deg", args.step_deg, *STEP_DEG_RANGE, f"{STEP_DEG_RANGE[0]:g}-{STEP_DEG_RANGE[1]:g} deg")
    engine = _engine(args)
    fuel = N_DODECANE if engine.combustion == "ci" else ISO_OCTANE
    _timing(args, engine)
    air_mass, fuel_mass = _charge(args, engine, fuel)
    outputs, trace = simulate_trace(
        rpm=args.rpm,
        air_mass_kg=air_mass,
        fuel_mass_kg=fuel_mass,
        specific_humidity_kg_per_kg=args.specific_humidity_g_per_kg * 1e-3,
        internal_egr_fraction=args.internal_egr_fraction,
        inlet_pressure_pa=args.inlet_pressure_kpa * 1e3,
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
