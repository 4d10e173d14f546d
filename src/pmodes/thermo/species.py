"""Species set, element matrix, constants and NASA-7 data of the pMODES product mixture.

The product mixture is the Olikara & Borman (SAE 750468) set of 11 species plus argon
(docs/physics.md §8), in the fixed order :data:`SPECIES`. The fuel vapour is appended as row
:data:`I_FUEL` of a *property table* built by :func:`species_table`.

Property table layout (float64, shape ``(n_species, 17)``), one row per species::

    [T_low_K, T_mid_K, T_high_K, a1..a7 (T_low..T_mid), a1..a7 (T_mid..T_high)]

with the NASA-7 polynomials (docs/physics.md §4; McBride, Gordon & Reno, NASA TM-4513, 1993)::

    cp/R  = a1 + a2 T + a3 T^2 + a4 T^3 + a5 T^4
    h/RT  = a1 + a2 T/2 + a3 T^2/3 + a4 T^3/4 + a5 T^4/5 + a6/T
    s°/R  = a1 ln T + a2 T + a3 T^2/2 + a4 T^3/3 + a5 T^4/4 + a7

Data source: the 12 product species are GRI-Mech 3.0 thermodynamics (G. P. Smith, D. M. Golden,
M. Frenklach, N. W. Moriarty, B. Eiteneer, M. Goldenberg, C. T. Bowman, R. K. Hanson, S. Song,
W. C. Gardiner Jr., V. V. Lissianski, Z. Qin, http://combustion.berkeley.edu/gri-mech/), taken from
Cantera's ``gri30.yaml`` with ``tools/extract_nasa7.py`` and embedded here as literals, so that pmodes
never needs Cantera at run time. Standard-state pressure is 1 atm (:data:`P_REF_PA`), as in GRI-Mech.
"""

from __future__ import annotations

import numpy as np

SPECIES = ("H", "O", "N", "H2", "OH", "CO", "NO", "O2", "H2O", "CO2", "N2", "Ar")
"""Product species, in the order used by every array of this package."""

I_H, I_O, I_N, I_H2, I_OH, I_CO, I_NO, I_O2, I_H2O, I_CO2, I_N2, I_AR = range(12)
I_FUEL = 12
"""Row of the fuel vapour in a table from :func:`species_table`."""
N_PRODUCT_SPECIES = 12
N_TABLE_SPECIES = 13

ELEMENTS = ("C", "H", "O", "N", "Ar")
I_EL_C, I_EL_H, I_EL_O, I_EL_N, I_EL_AR = range(5)
N_ELEMENTS = 5

R_J_PER_MOL_K = 8.314462618
"""Molar gas constant [J/(mol K)] (CODATA 2018, exact since the 2019 SI)."""
P_REF_PA = 101325.0
"""Standard-state pressure of the NASA-7 data [Pa] (1 atm)."""
T_REF_K = 298.15
"""Thermochemical reference temperature [K]."""

ATOMIC_MASS_KG_PER_MOL = np.array([12.011e-3, 1.008e-3, 15.999e-3, 14.007e-3, 39.95e-3])
"""Standard atomic weights of C, H, O, N, Ar [kg/mol] (IUPAC abridged values, as Cantera uses)."""

ELEMENT_MATRIX = np.array(
    [
        # C  H  O  N  Ar
        [0, 1, 0, 0, 0],  # H
        [0, 0, 1, 0, 0],  # O
        [0, 0, 0, 1, 0],  # N
        [0, 2, 0, 0, 0],  # H2
        [0, 1, 1, 0, 0],  # OH
        [1, 0, 1, 0, 0],  # CO
        [0, 0, 1, 1, 0],  # NO
        [0, 0, 2, 0, 0],  # O2
        [0, 2, 1, 0, 0],  # H2O
        [1, 0, 2, 0, 0],  # CO2
        [0, 0, 0, 2, 0],  # N2
        [0, 0, 0, 0, 1],  # Ar
    ],
    dtype=np.float64,
)
"""Atoms of element e (columns, :data:`ELEMENTS` order) in one molecule of species j (rows), shape (12, 5)."""

MOLAR_MASS_KG_PER_MOL = ELEMENT_MATRIX @ ATOMIC_MASS_KG_PER_MOL
"""Molar mass of each product species [kg/mol], shape (12,)."""

DRY_AIR_MOLE_FRACTIONS = np.zeros(N_PRODUCT_SPECIES)
"""Dry air in :data:`SPECIES` order: x_O2 0.2095, x_N2 0.7809, x_Ar 0.0093, x_CO2 0.0003 (sums to 1)."""
DRY_AIR_MOLE_FRACTIONS[I_O2] = 0.2095
DRY_AIR_MOLE_FRACTIONS[I_N2] = 0.7809
DRY_AIR_MOLE_FRACTIONS[I_AR] = 0.0093
DRY_AIR_MOLE_FRACTIONS[I_CO2] = 0.0003

# fmt: off
# GRI-Mech 3.0 (Smith et al.), extracted from Cantera's gri30.yaml by tools/extract_nasa7.py.
# Row layout: [T_low, T_mid, T_high, a1..a7 low range, a1..a7 high range].
_PRODUCT_NASA7 = (
    # H
    (200.0, 1000.0, 3500.0, 2.5, 7.05332819e-13, -1.99591964e-15, 2.30081632e-18, -9.27732332e-22, 25473.6599, -0.446682853, 2.50000001, -2.30842973e-11, 1.61561948e-14, -4.73515235e-18, 4.98197357e-22, 25473.6599, -0.446682914),
    # O
    (200.0, 1000.0, 3500.0, 3.1682671, -0.00327931884, 6.64306396e-06, -6.12806624e-09, 2.11265971e-12, 29122.2592, 2.05193346, 2.56942078, -8.59741137e-05, 4.19484589e-08, -1.00177799e-11, 1.22833691e-15, 29217.5791, 4.78433864),
    # N
    (200.0, 1000.0, 6000.0, 2.5, 0.0, 0.0, 0.0, 0.0, 56104.637, 4.1939087, 2.4159429, 0.00017489065, -1.1902369e-07, 3.0226245e-11, -2.0360982e-15, 56133.773, 4.6496096),
    # H2
    (200.0, 1000.0, 3500.0, 2.34433112, 0.00798052075, -1.9478151e-05, 2.01572094e-08, -7.37611761e-12, -917.935173, 0.683010238, 3.3372792, -4.94024731e-05, 4.99456778e-07, -1.79566394e-10, 2.00255376e-14, -950.158922, -3.20502331),
    # OH
    (200.0, 1000.0, 3500.0, 3.99201543, -0.00240131752, 4.61793841e-06, -3.88113333e-09, 1.3641147e-12, 3615.08056, -0.103925458, 3.09288767, 0.000548429716, 1.26505228e-07, -8.79461556e-11, 1.17412376e-14, 3858.657, 4.4766961),
    # CO
    (200.0, 1000.0, 3500.0, 3.57953347, -0.00061035368, 1.01681433e-06, 9.07005884e-10, -9.04424499e-13, -14344.086, 3.50840928, 2.71518561, 0.00206252743, -9.98825771e-07, 2.30053008e-10, -2.03647716e-14, -14151.8724, 7.81868772),
    # NO
    (200.0, 1000.0, 6000.0, 4.2184763, -0.004638976, 1.1041022e-05, -9.3361354e-09, 2.803577e-12, 9844.623, 2.2808464, 3.2606056, 0.0011911043, -4.2917048e-07, 6.9457669e-11, -4.0336099e-15, 9920.9746, 6.3693027),
    # O2
    (200.0, 1000.0, 3500.0, 3.78245636, -0.00299673416, 9.84730201e-06, -9.68129509e-09, 3.24372837e-12, -1063.94356, 3.65767573, 3.28253784, 0.00148308754, -7.57966669e-07, 2.09470555e-10, -2.16717794e-14, -1088.45772, 5.45323129),
    # H2O
    (200.0, 1000.0, 3500.0, 4.19864056, -0.0020364341, 6.52040211e-06, -5.48797062e-09, 1.77197817e-12, -30293.7267, -0.849032208, 3.03399249, 0.00217691804, -1.64072518e-07, -9.7041987e-11, 1.68200992e-14, -30004.2971, 4.9667701),
    # CO2
    (200.0, 1000.0, 3500.0, 2.35677352, 0.00898459677, -7.12356269e-06, 2.45919022e-09, -1.43699548e-13, -48371.9697, 9.90105222, 3.85746029, 0.00441437026, -2.21481404e-06, 5.23490188e-10, -4.72084164e-14, -48759.166, 2.27163806),
    # N2
    (300.0, 1000.0, 5000.0, 3.298677, 0.0014082404, -3.963222e-06, 5.641515e-09, -2.444854e-12, -1020.8999, 3.950372, 2.92664, 0.0014879768, -5.68476e-07, 1.0097038e-10, -6.753351e-15, -922.7977, 5.980528),
    # AR
    (300.0, 1000.0, 5000.0, 2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.366, 2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.366),
)
# fmt: on

PRODUCT_TABLE = np.array(_PRODUCT_NASA7, dtype=np.float64)
"""NASA-7 property table of the 12 product species, shape (12, 17)."""
PRODUCT_TABLE.setflags(write=False)
ELEMENT_MATRIX.setflags(write=False)
MOLAR_MASS_KG_PER_MOL.setflags(write=False)
DRY_AIR_MOLE_FRACTIONS.setflags(write=False)


def species_table(fuel=None) -> np.ndarray:
    """Return the (13, 17) property table: the 12 product species, then the fuel as row :data:`I_FUEL`.

    Parameters
    ----------
    fuel : Fuel or None
        A :class:`pmodes.thermo.fuel.Fuel` (anything with a ``nasa7`` attribute of 17 floats). ``None`` gives
        a fuel row of zeros that must not be used (``cp = 0``); use it only when no fuel is present.

    Returns
    -------
    numpy.ndarray
        A new, writable float64 array of shape (13, 17).
    """
    table = np.zeros((N_TABLE_SPECIES, 17))
    table[:N_PRODUCT_SPECIES] = PRODUCT_TABLE
    if fuel is not None:
        table[I_FUEL] = np.asarray(fuel.nasa7, dtype=np.float64)
    else:
        table[I_FUEL, :3] = PRODUCT_TABLE[I_N2, :3]
    return table


def species_molar_mass(fuel=None) -> np.ndarray:
    """Return the (13,) molar masses [kg/mol] in table order (products, then the fuel; 0 if ``fuel`` is None)."""
    m = np.zeros(N_TABLE_SPECIES)
    m[:N_PRODUCT_SPECIES] = MOLAR_MASS_KG_PER_MOL
    if fuel is not None:
        m[I_FUEL] = fuel.molar_mass_kg_per_mol
    return m
