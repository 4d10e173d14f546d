"""Print the NASA-7 literal arrays embedded in ``src/pmodes/thermo/species.py`` and ``fuel.py``.

Development-time tool only (needs Cantera); pmodes never imports Cantera at run time.

Sources read from Cantera's data directory:

* ``gri30.yaml`` -- GRI-Mech 3.0 thermodynamics (Smith, Golden, Frenklach, Moriarty, Eiteneer, Goldenberg,
  Bowman, Hanson, Song, Gardiner, Lissianski, Qin, http://combustion.berkeley.edu/gri-mech/) for the 12
  product species.
* ``nasa_gas.yaml`` -- McBride, Gordon & Reno, NASA TM-4513 (1993) for iso-octane (``C8H18,isooctane``) and
  ethanol (``C2H5OH``).
* ``nDodecane_Reitz.yaml`` -- the n-dodecane mechanism shipped with Cantera (``c12h26``).

Run: ``python tools/extract_nasa7.py``; paste the output into the modules (rows are
[T_low, T_mid, T_high, a1..a7 low range, a1..a7 high range]).
"""

from __future__ import annotations

import cantera as ct

PRODUCTS = ("H", "O", "N", "H2", "OH", "CO", "NO", "O2", "H2O", "CO2", "N2", "AR")
FUELS = (("nasa_gas.yaml", "C8H18,isooctane"), ("nasa_gas.yaml", "C2H5OH"), ("nDodecane_Reitz.yaml", "c12h26"))


def row(species: ct.Species) -> list[float]:
    """Return [T_low, T_mid, T_high, low a1..a7, high a1..a7] from a Cantera NASA-7 species."""
    c = species.thermo.coeffs  # Cantera order: [T_mid, high a1..a7, low a1..a7]
    return [species.thermo.min_temp, c[0], species.thermo.max_temp, *c[8:15], *c[1:8]]


def main() -> None:
    by_name = {s.name.upper(): s for s in ct.Species.list_from_file("gri30.yaml")}
    print("_PRODUCT_NASA7 = (")
    for name in PRODUCTS:
        print(f"    # {name}")
        print("    (" + ", ".join(repr(float(v)) for v in row(by_name[name])) + "),")
    print(")")
    for path, name in FUELS:
        s = {sp.name: sp for sp in ct.Species.list_from_file(path)}[name]
        print(f"# {name} from {path}; composition {s.composition}; molar mass from Cantera")
        print("(" + ", ".join(repr(float(v)) for v in row(s)) + ")")


if __name__ == "__main__":
    main()
