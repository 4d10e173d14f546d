"""Fuels: composition, molar mass, lower heating value and NASA-7 vapour data; stoichiometric air-fuel ratio.

A fuel is C_c H_h O_o N_n vapour. Its lower heating value (LHV) is evaluated from the embedded NASA-7 data
at T_REF = 298.15 K with products CO2 + H2O (vapour) and N2 (Heywood 1988, §3.5)::

    LHV = [h°_fuel + a_s h°_O2 - c h°_CO2 - (h/2) h°_H2O - (n/2) h°_N2] / M_fuel,
    a_s = c + h/4 - o/2   (mol O2 per mol fuel, docs/physics.md §8)

Presets (data are the sources' own; nothing is tuned):

* :data:`ISO_OCTANE` (gasoline surrogate): ``C8H18,isooctane`` of McBride, Gordon & Reno, NASA TM-4513 (1993),
  as shipped in Cantera's ``nasa_gas.yaml`` (note "X 4/85"). Its own formation enthalpy (-224.0 kJ/mol)
  gives a vapour LHV of 44.65 MJ/kg (the liquid's 44.3 MJ/kg plus 0.31 MJ/kg of vaporisation), kept as is.
* :data:`ETHANOL`: ``C2H5OH`` of the same NASA TM-4513 set (note "L 8/88"); vapour LHV 27.73 MJ/kg.
* :data:`N_DODECANE` (diesel surrogate): ``c12h26`` of Cantera's ``nDodecane_Reitz.yaml``; vapour LHV 44.46 MJ/kg.

All LHVs here are for fuel *vapour* (the state the NASA data describe).

:meth:`Fuel.from_lhv` builds any C_c H_h O_o fuel from its LHV (see there).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pmodes.thermo import nasa7
from pmodes.thermo.species import (
    ATOMIC_MASS_KG_PER_MOL,
    DRY_AIR_MOLE_FRACTIONS,
    I_CO2,
    I_H2O,
    I_N2,
    I_O2,
    MOLAR_MASS_KG_PER_MOL,
    PRODUCT_TABLE,
    R_J_PER_MOL_K,
    T_REF_K,
)


def _h_J_per_mol(row: np.ndarray, T_K: float) -> float:
    return R_J_PER_MOL_K * T_K * nasa7.h_RT.py_func(row.reshape(1, 17), 0, T_K)


@dataclasses.dataclass(frozen=True)
class Fuel:
    """A fuel vapour C_c H_h O_o N_n with its NASA-7 data.

    Attributes
    ----------
    name : str
    C, H, O, N : float
        Atoms per molecule.
    molar_mass_kg_per_mol : float
    lhv_J_per_kg : float
        Lower heating value at 298.15 K, consistent with ``nasa7`` and the product data (checked on creation
        to 1e-9 relative).
    nasa7 : tuple of 17 floats
        Property-table row [T_low, T_mid, T_high, a1..a7 low, a1..a7 high].
    source : str
        Where the data come from.
    """

    name: str
    C: float
    H: float
    O: float
    N: float
    molar_mass_kg_per_mol: float
    lhv_J_per_kg: float
    nasa7: tuple
    source: str = ""

    def __post_init__(self):
        for field in ("C", "H", "O", "N", "molar_mass_kg_per_mol", "lhv_J_per_kg"):
            value = getattr(self, field)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"Fuel {self.name!r}: {field} must be finite and >= 0, got {value!r}")
        if len(self.nasa7) != 17 or not all(math.isfinite(v) for v in self.nasa7):
            raise ValueError(f"Fuel {self.name!r}: nasa7 must be 17 finite floats, got {self.nasa7!r}")
        lhv = lhv_from_nasa7_J_per_kg(self.C, self.H, self.O, self.N, self.molar_mass_kg_per_mol, self.nasa7)
        if abs(lhv - self.lhv_J_per_kg) > 1e-9 * max(abs(lhv), 1.0):
            raise ValueError(
                f"Fuel {self.name!r}: lhv_J_per_kg={self.lhv_J_per_kg!r} disagrees with its NASA-7 data ({lhv!r})"
            )

    @property
    def o2_per_fuel_mol(self) -> float:
        """Stoichiometric O2 demand a_s = C + H/4 - O/2 [mol O2 / mol fuel]."""
        return self.C + self.H / 4.0 - self.O / 2.0

    def stoichiometric_afr(self) -> float:
        """Stoichiometric mass air-fuel ratio [kg dry air / kg fuel] for :data:`DRY_AIR_MOLE_FRACTIONS`."""
        n_air = self.o2_per_fuel_mol / DRY_AIR_MOLE_FRACTIONS[I_O2]
        m_air = n_air * float(DRY_AIR_MOLE_FRACTIONS @ MOLAR_MASS_KG_PER_MOL)
        return m_air / self.molar_mass_kg_per_mol

    @classmethod
    def from_nasa7(cls, name, C, H, O, N, nasa7, source="") -> "Fuel":
        """Build a fuel from its NASA-7 row; the LHV follows from the data."""
        M = molar_mass_kg_per_mol(C, H, O, N)
        row = tuple(float(v) for v in nasa7)
        return cls(name, float(C), float(H), float(O), float(N), M, lhv_from_nasa7_J_per_kg(C, H, O, N, M, row), row, source)

    @classmethod
    def from_lhv(cls, name, C, H, O, lhv_J_per_kg, N=0.0) -> "Fuel":
        """Build a generic C_c H_h O_o N_n fuel vapour whose NASA-7 data reproduce ``lhv_J_per_kg`` exactly.

        cp shape: a harmonic-oscillator mode-count scaling of the iso-octane NASA-7 cp (McBride et al. 1993)::

            cp/R(T) = 4 + f (cp_iC8H18/R(T) - 4),   f = (3 N_atoms - 6) / (3*26 - 6)

        i.e. 4 R of translation and rotation (non-linear molecule) plus a vibrational part proportional to the
        number of vibrational modes. The entropy constant a7 is scaled the same way (entropy hardly matters for
        the unburned charge). The enthalpy constant a6 (both ranges, shifted together so h stays continuous) is
        then set so that the LHV computed by :func:`lhv_from_nasa7_J_per_kg` equals ``lhv_J_per_kg``.
        """
        for field, value in (("C", C), ("H", H), ("O", O), ("N", N), ("lhv_J_per_kg", lhv_J_per_kg)):
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"Fuel.from_lhv {name!r}: {field} must be finite and >= 0, got {value!r}")
        n_atoms = C + H + O + N
        if n_atoms < 3:
            raise ValueError(f"Fuel.from_lhv {name!r}: needs at least 3 atoms per molecule, got {n_atoms!r}")
        f = (3.0 * n_atoms - 6.0) / 72.0
        ref = np.array(_ISO_OCTANE_NASA7)
        row = ref.copy()
        for o in (3, 10):
            row[o] = 4.0 + f * (ref[o] - 4.0)
            row[o + 1 : o + 5] = f * ref[o + 1 : o + 5]
            row[o + 6] = f * ref[o + 6]
        # make h continuous at T_mid after scaling, then shift both a6 to hit the LHV
        T_mid = row[1]
        lo = row.copy()
        lo[10:17] = lo[3:10]
        hi = row.copy()
        hi[3:10] = hi[10:17]
        row[12 + 3] += (_h_J_per_mol(lo, T_mid) - _h_J_per_mol(hi, T_mid)) / R_J_PER_MOL_K
        s_gap = nasa7.s_R.py_func(lo.reshape(1, 17), 0, T_mid) - nasa7.s_R.py_func(hi.reshape(1, 17), 0, T_mid)
        row[16] += s_gap
        M = molar_mass_kg_per_mol(C, H, O, N)
        lhv0 = lhv_from_nasa7_J_per_kg(C, H, O, N, M, row)
        # LHV = (h_fuel - h_products)/M: raising a6 by d raises h_fuel by R d at every T
        d = (lhv_J_per_kg - lhv0) * M / R_J_PER_MOL_K
        row[8] += d
        row[15] += d
        row_t = tuple(float(v) for v in row)
        lhv = lhv_from_nasa7_J_per_kg(C, H, O, N, M, row_t)
        src = (
            f"generic: cp scaled from iso-octane (NASA TM-4513) by vibrational mode count f={f:.4f}; "
            f"a6 set to LHV {lhv_J_per_kg:.6g} J/kg"
        )
        # lhv equals lhv_J_per_kg to rounding; store the computed one so the consistency check is exact
        return cls(name, float(C), float(H), float(O), float(N), M, lhv, row_t, src)


def molar_mass_kg_per_mol(C, H, O, N=0.0) -> float:
    """Molar mass [kg/mol] of C_c H_h O_o N_n from IUPAC standard atomic weights."""
    return float(ATOMIC_MASS_KG_PER_MOL[:4] @ np.array([C, H, O, N], dtype=np.float64))


def lhv_from_nasa7_J_per_kg(C, H, O, N, molar_mass, nasa7_row) -> float:
    """Lower heating value [J/kg] at 298.15 K from NASA-7 data (products CO2, H2O vapour, N2)."""
    row = np.asarray(nasa7_row, dtype=np.float64)
    a_s = C + H / 4.0 - O / 2.0
    T = T_REF_K
    h = {j: _h_J_per_mol(PRODUCT_TABLE[j], T) for j in (I_O2, I_CO2, I_H2O, I_N2)}
    dh = _h_J_per_mol(row, T) + a_s * h[I_O2] - C * h[I_CO2] - H / 2.0 * h[I_H2O] - N / 2.0 * h[I_N2]
    return dh / molar_mass


# McBride, Gordon & Reno, NASA TM-4513 (1993) via Cantera nasa_gas.yaml "C8H18,isooctane" (X 4/85)
_ISO_OCTANE_NASA7 = (
    200.0, 1000.0, 6000.0,
    0.815737338, 0.0732643959, 1.78300688e-05, -6.9358962e-08, 3.21629382e-11, -30477.2862, 24.1509994,
    15.9899273, 0.055318479, -1.95267072e-05, 3.11779172e-09, -1.85312577e-13, -35875.7973, -60.1161414,
)  # fmt: skip
# McBride, Gordon & Reno, NASA TM-4513 (1993) via Cantera nasa_gas.yaml "C2H5OH" (L 8/88)
_ETHANOL_NASA7 = (
    200.0, 1000.0, 6000.0,
    4.85868178, -0.0037400674, 6.95550267e-05, -8.86541147e-08, 3.5168443e-11, -29996.1309, 4.80192294,
    6.5628977, 0.0152034264, -5.38922247e-06, 8.62150224e-10, -5.12824683e-14, -31525.7984, -9.47557644,
)  # fmt: skip
# Cantera nDodecane_Reitz.yaml "c12h26" (n-dodecane mechanism shipped with Cantera; note "-therm")
_N_DODECANE_NASA7 = (
    300.0, 1391.0, 5000.0,
    -2.62181594, 0.147237711, -9.43970271e-05, 3.07441268e-08, -4.0360223e-12, -40065.4253, 50.0994626,
    38.5095037, 0.0563550048, -1.914932e-05, 2.96024862e-09, -1.7124415e-13, -54884.3465, -172.670922,
)  # fmt: skip

ISO_OCTANE = Fuel.from_nasa7(
    "iso-octane", 8, 18, 0, 0, _ISO_OCTANE_NASA7, "McBride, Gordon & Reno, NASA TM-4513 (1993), C8H18,isooctane"
)
"""Gasoline surrogate, 2,2,4-trimethylpentane vapour; vapour LHV from its own data (44.65 MJ/kg)."""
ETHANOL = Fuel.from_nasa7("ethanol", 2, 6, 1, 0, _ETHANOL_NASA7, "McBride, Gordon & Reno, NASA TM-4513 (1993), C2H5OH")
"""Ethanol vapour; LHV from its own data."""
N_DODECANE = Fuel.from_nasa7("n-dodecane", 12, 26, 0, 0, _N_DODECANE_NASA7, "Cantera nDodecane_Reitz.yaml, c12h26")
"""Diesel surrogate, n-dodecane vapour; LHV from its own data."""
