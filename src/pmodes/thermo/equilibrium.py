"""Chemical equilibrium of the 11 + Ar product species at given T, p and element amounts.

Method: element-potential Newton iteration of Gordon & McBride (NASA RP-1311, 1994, §2-3) for a fixed
(T, p), written for the 12 ideal-gas species of :mod:`pmodes.thermo.species`. At equilibrium every species
satisfies (docs/physics.md §8 restated with Lagrange multipliers; one source of thermodynamic truth: the g°/RT are the
NASA-7 data of the property table, so no separate K_p fits are used)::

    ln n_j = ln N - g°_j/RT - ln(p/p°) + sum_i a_ij pi_i,     sum_j a_ij n_j = b_i,     sum_j n_j = N

with pi_i = lambda_i/RT the dimensionless element potentials. Each iteration linearises these about the
current n_j (RP-1311 eqs. 2.24-2.26 for a TP problem) and solves the (m+1) x (m+1) symmetric system for
(pi, Delta ln N), m = number of elements present, then updates ln n_j with the step damping of RP-1311
eqs. 3.1-3.2 (majors change by at most a factor e^2 per step; a trace species may grow to at most x = 1e-4).
After an undamped step the chemical-potential condition holds exactly, so convergence is tested on the true
residuals: every element balance and sum n_j = N within :data:`TOLERANCE` (relative).

Cold start (docs/physics.md §8, "ECP guess"): complete combustion when oxygen suffices, otherwise the water-gas
shift CO + H2O = CO2 + H2 with K from the same NASA-7 Gibbs energies; N -> N2, Ar -> Ar; every other species
at x = 1e-9. Warm start: the composition implied by the stored element potentials at the new (T, p).

Elements of zero amount are removed together with every species that contains them. Carbon needs at least as
much oxygen (O >= C), otherwise no gaseous solution exists (solid carbon is not modelled).

State vector (float64, length :data:`STATE_SIZE` = 6), owned by the caller::

    state[0:5] = pi_C, pi_H, pi_O, pi_N, pi_Ar   (NaN for an absent element)
    state[5]   = ln(N / sum b)                    (NaN: no valid state -> cold start)

Freeze temperature (docs/physics.md §8; Bremo's T_freeze 1400-1900 K, 1600 K after Grill): the *solver* converges
over 600-3500 K; the *engine* freezes the burned-gas composition below :data:`FREEZE_TEMPERATURE_K` = 1600 K by
calling :func:`frozen_or_equilibrium`, which returns the equilibrium at max(T, 1600 K) and the same p.
The public :func:`equilibrium` never freezes.

Kernels never raise; they return a negative code (:data:`ERR_INPUT`, :data:`ERR_ELEMENTS`,
:data:`ERR_NOT_CONVERGED`, :data:`ERR_SINGULAR`). The Python wrapper raises :class:`EquilibriumError`.
"""

from __future__ import annotations

import math

import numpy as np

from pmodes.jit import njit
from pmodes.thermo.nasa7 import gibbs_RT_all
from pmodes.thermo.species import (
    ELEMENT_MATRIX,
    ELEMENTS,
    N_ELEMENTS,
    N_PRODUCT_SPECIES,
    P_REF_PA,
    SPECIES,
    species_table,
)

STATE_SIZE = 6
FREEZE_TEMPERATURE_K = 1600.0
"""Below this temperature the engine uses the equilibrium composition at this temperature (frozen)."""
T_MIN_K = 600.0
"""Lowest temperature accepted by :func:`equilibrium` [K] (docs/physics.md §8, ECP range)."""
T_MAX_K = 3500.0
"""Highest temperature accepted by :func:`equilibrium` [K] (upper limit of the GRI-Mech 3.0 fits)."""
P_MIN_PA = 1.0e3
P_MAX_PA = 1.0e8
TOLERANCE = 1e-12
"""Convergence: max relative residual of each element balance and of sum n = N after an undamped step."""
TRACK_TOLERANCE = 1e-6
"""Acceptance of a tracking update: the same residuals within 1e-6 (composition within ~1e-6 relative of the
converged equilibrium); the element balances are then closed to rounding by a linear projection."""
MAX_ITER = 80
ERR_INPUT = -1
ERR_ELEMENTS = -2
ERR_NOT_CONVERGED = -3
ERR_SINGULAR = -4

_A = np.ascontiguousarray(ELEMENT_MATRIX)
_NS = N_PRODUCT_SPECIES
_NE = N_ELEMENTS
_LN_X_TRACE = -18.420680743952367  # ln(1e-8): below this a species is "trace" (RP-1311 eq. 3.2)
_LN_X_TRACE_CAP = -9.210340371976182  # ln(1e-4): the most a trace species may grow to in one step
_LN_X_START = -20.72326583694641  # ln(1e-9): start value of species absent from the major guess
# work-array layout (one allocation per call)
_W_G, _W_LNN, _W_N, _W_DLN, _W_MAT, _W_RHS, _W_BN, _W_ACT, _W_SC = 0, 16, 28, 40, 52, 88, 95, 100, 112
_W_LAM, _W_LNNT, _W_RES, _W_SAVE = 117, 118, 119, 120
_W_SIZE = 125
# sparse element content of each species: first element (index, count) and second (index or -1, count)
_E1 = np.array([1, 2, 3, 1, 1, 0, 2, 2, 1, 0, 3, 4], dtype=np.int64)
_C1 = np.array([1.0, 1.0, 1.0, 2.0, 1.0, 1.0, 1.0, 2.0, 2.0, 1.0, 2.0, 1.0])
_E2 = np.array([-1, -1, -1, -1, 2, 2, 3, -1, 2, 2, -1, -1], dtype=np.int64)
_C2 = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0])


class EquilibriumError(ValueError):
    """The equilibrium solver failed; the message states T, p and the element amounts."""


def new_state() -> np.ndarray:
    """Return a state vector marked invalid (all NaN), so the next solve starts cold."""
    return np.full(STATE_SIZE, np.nan)


@njit
def _setup(table, T_K, p_Pa, b, w):
    """Validate inputs, normalise b, mark active elements and species, fill g°/RT. Returns m (>=1) or an error."""
    if not (T_K > 0.0 and T_K < 1.0e5 and p_Pa > 0.0 and p_Pa < 1.0e12):
        return ERR_INPUT
    bt = 0.0
    for i in range(_NE):
        if not (b[i] >= 0.0 and b[i] < 1.0e300):
            return ERR_INPUT
        bt += b[i]
    if not bt > 0.0:
        return ERR_ELEMENTS
    m = 0
    for i in range(_NE):
        w[_W_BN + i] = b[i] / bt
        if b[i] > 0.0:
            m += 1
    for j in range(_NS):
        ok = 1.0
        for i in range(_NE):
            if _A[j, i] > 0.0 and b[i] <= 0.0:
                ok = 0.0
        w[_W_ACT + j] = ok
    # every present element needs a species to live in; carbon needs oxygen (CO, CO2)
    for i in range(_NE):
        if not b[i] > 0.0:
            continue
        found = False
        for j in range(_NS):
            if w[_W_ACT + j] > 0.0 and _A[j, i] > 0.0:
                found = True
        if not found:
            return ERR_ELEMENTS
    if b[0] > b[2] * (1.0 + 1e-12):
        return ERR_ELEMENTS
    gibbs_RT_all(table[:_NS], T_K, w[_W_G : _W_G + _NS])
    return m


@njit
def _cold_start(T_K, w):
    """Major-species guess (complete combustion or water-gas shift), ln n in w; returns ln N."""
    C = w[_W_BN + 0]
    H = w[_W_BN + 1]
    O = w[_W_BN + 2]
    N = w[_W_BN + 3]
    Ar = w[_W_BN + 4]
    n = w[_W_N : _W_N + _NS]
    for j in range(_NS):
        n[j] = 0.0
    n[10] = N / 2.0
    n[11] = Ar
    if O >= 2.0 * C + H / 2.0:
        n[9] = C
        n[8] = H / 2.0
        n[7] = (O - 2.0 * C - H / 2.0) / 2.0
    else:
        # CO + H2O = CO2 + H2, K = exp(-(g_CO2 + g_H2 - g_CO - g_H2O)); unknown c2 = n_CO2
        g = w[_W_G : _W_G + _NS]
        K = math.exp(-(g[9] + g[3] - g[5] - g[8]))
        D = O - C
        lo = max(0.0, D - H / 2.0)
        hi = min(C, D)
        for _ in range(60):
            c2 = 0.5 * (lo + hi)
            f = K * (C - c2) * (D - c2) - c2 * (H / 2.0 - D + c2)
            if f > 0.0:
                lo = c2
            else:
                hi = c2
        c2 = 0.5 * (lo + hi)
        n[9] = c2
        n[5] = C - c2
        n[8] = max(D - c2, 0.0)
        n[3] = max(H / 2.0 - D + c2, 0.0)
    total = 0.0
    for j in range(_NS):
        total += n[j]
    floor = total * 1e-9
    for j in range(_NS):
        if w[_W_ACT + j] > 0.0:
            w[_W_LNN + j] = math.log(max(n[j], floor))
        else:
            w[_W_LNN + j] = -math.inf
    return math.log(total)


@njit
def _warm_start(p_Pa, state, m, w):
    """ln n from stored element potentials at the new (T, p); returns ln N or NaN when the state is unusable."""
    lnN = state[5]
    if not math.isfinite(lnN):
        return math.nan
    for i in range(_NE):
        present = w[_W_BN + i] > 0.0
        if present != math.isfinite(state[i]):
            return math.nan
    lnp = math.log(p_Pa / P_REF_PA)
    for j in range(_NS):
        if w[_W_ACT + j] > 0.0:
            s = -w[_W_G + j] - lnp
            for i in range(_NE):
                if _A[j, i] > 0.0:
                    s += _A[j, i] * state[i]
            # a large jump in T can make the old potentials predict x >> 1; cap, the damping does the rest
            w[_W_LNN + j] = lnN + min(s, 2.0)
        else:
            w[_W_LNN + j] = -math.inf
    return lnN


@njit
def _gauss_solve(mat, rhs, size):
    """Solve mat x = rhs in place (x in rhs) by Gaussian elimination with partial pivoting; False if singular."""
    for c in range(size):
        piv = c
        best = abs(mat[c, c])
        for r in range(c + 1, size):
            if abs(mat[r, c]) > best:
                best = abs(mat[r, c])
                piv = r
        if not best > 0.0 or not math.isfinite(best):
            return False
        if piv != c:
            for k in range(size):
                t = mat[c, k]
                mat[c, k] = mat[piv, k]
                mat[piv, k] = t
            t = rhs[c]
            rhs[c] = rhs[piv]
            rhs[piv] = t
        inv = 1.0 / mat[c, c]
        for r in range(c + 1, size):
            f = mat[r, c] * inv
            if f != 0.0:
                for k in range(c + 1, size):
                    mat[r, k] -= f * mat[c, k]
                rhs[r] -= f * rhs[c]
    for c in range(size - 1, -1, -1):
        s = rhs[c]
        for k in range(c + 1, size):
            s -= mat[c, k] * rhs[k]
        rhs[c] = s / mat[c, c]
    return True


@njit
def _build_and_solve(n, total, Nt, mu, w, mat, rhs, with_n_row):
    """Assemble the 6 x 6 Newton system (5 element rows + the ln N row) and solve it in place into ``rhs``.

    Element rows: sum_i [sum_j a_kj a_ij n_j] pi_i + [sum_j a_kj n_j] dlnN = b_k + sum_j a_kj n_j (mu_j - 1);
    ln N row:     sum_i [sum_j a_ij n_j] pi_i + (sum n - N) dlnN = N - sum n + sum_j n_j mu_j.
    With ``with_n_row`` False only the 5 x 5 block is solved with rhs = b - A n (the element projection).
    Absent elements get identity rows (their pi is 0 and unused). Returns False when singular.
    """
    for r in range(6):
        rhs[r] = 0.0
        for c in range(6):
            mat[r, c] = 0.0
    for j in range(_NS):
        nj = n[j]
        if nj == 0.0:
            continue
        e1 = _E1[j]
        e2 = _E2[j]
        a1 = _C1[j] * nj
        mat[e1, e1] += a1 * _C1[j]
        mat[e1, 5] += a1
        if with_n_row:
            rhs[e1] += a1 * (mu[j] - 1.0)
            rhs[5] += nj * mu[j]
        else:
            rhs[e1] -= a1
        if e2 >= 0:
            a2 = _C2[j] * nj
            mat[e2, e2] += a2 * _C2[j]
            mat[e1, e2] += a1 * _C2[j]
            mat[e2, 5] += a2
            if with_n_row:
                rhs[e2] += a2 * (mu[j] - 1.0)
            else:
                rhs[e2] -= a2
    for r in range(5):
        bn = w[_W_BN + r]
        if bn > 0.0:
            rhs[r] += bn
        else:
            mat[r, r] = 1.0
            rhs[r] = 0.0
            mat[r, 5] = 0.0
        for c in range(r + 1, 5):
            mat[c, r] = mat[r, c]
        mat[5, r] = mat[r, 5]
    size = 6
    if with_n_row:
        mat[5, 5] = total - Nt
        rhs[5] += Nt - total
    else:
        size = 5
    # symmetric diagonal scaling keeps trace elements (tiny rows) well conditioned
    for r in range(5):
        d = mat[r, r]
        sc = 1.0 / math.sqrt(d) if d > 0.0 else 1.0
        w[_W_SC + r] = sc
        for c in range(6):
            mat[r, c] *= sc
            mat[c, r] *= sc
        rhs[r] *= sc
    if not _gauss_solve(mat, rhs, size):
        return False
    for r in range(5):
        rhs[r] *= w[_W_SC + r]
    return True


@njit
def _iterate(p_Pa, lnN, max_iter, tol, w, state, x_out):
    """Damped Gordon-McBride Newton iterations from ln n in w.

    Stops when, after an undamped step, every element balance and sum n = N hold to ``tol`` (relative).
    Returns the iterations done (>= 0) or :data:`ERR_NOT_CONVERGED` / :data:`ERR_SINGULAR`; the current
    ln N and last damping factor are left in w so that a later call can continue.
    """
    lnp = math.log(p_Pa / P_REF_PA)
    mat = w[_W_MAT : _W_MAT + 36].reshape((6, 6))
    rhs = w[_W_RHS : _W_RHS + 6]
    n = w[_W_N : _W_N + _NS]
    lnn = w[_W_LNN : _W_LNN + _NS]
    dln = w[_W_DLN : _W_DLN + _NS]
    last_lambda = w[_W_LAM]
    for it in range(max_iter + 1):
        Nt = math.exp(lnN)
        total = 0.0
        for j in range(_NS):
            n[j] = math.exp(lnn[j]) if w[_W_ACT + j] > 0.0 else 0.0
            total += n[j]
        if last_lambda == 1.0:
            worst = abs(total - Nt) / Nt
            for i in range(_NE):
                bn = w[_W_BN + i]
                if bn > 0.0:
                    s = 0.0
                    for j in range(_NS):
                        s += _A[j, i] * n[j]
                    r = abs(s - bn) / bn
                    if r > worst:
                        worst = r
            w[_W_RES] = worst
            if worst < tol:
                for i in range(_NE):
                    state[i] = rhs[i] if w[_W_BN + i] > 0.0 else math.nan
                state[5] = lnN
                for j in range(_NS):
                    x_out[j] = n[j] / total
                w[_W_LNNT] = lnN
                return it
        if it == max_iter:
            break
        # chemical potentials mu_j/RT, kept in dln until the step is formed
        for j in range(_NS):
            dln[j] = w[_W_G + j] + lnn[j] - lnN + lnp if n[j] > 0.0 else 0.0
        if not _build_and_solve(n, total, Nt, dln, w, mat, rhs, True):
            return ERR_SINGULAR
        dlnN = rhs[5]
        # step and damping (RP-1311 eqs. 3.1-3.2)
        big = 5.0 * abs(dlnN)
        lam = 1.0
        for j in range(_NS):
            if n[j] == 0.0:
                dln[j] = 0.0
                continue
            s = dlnN - dln[j] + _C1[j] * rhs[_E1[j]]
            if _E2[j] >= 0:
                s += _C2[j] * rhs[_E2[j]]
            dln[j] = s
            lnx = lnn[j] - lnN
            if lnx > _LN_X_TRACE:
                if abs(s) > big:
                    big = abs(s)
            elif s - dlnN > 0.0:
                cap = (_LN_X_TRACE_CAP - lnx) / (s - dlnN)
                if cap < lam:
                    lam = abs(cap)
        if big > 2.0 and 2.0 / big < lam:
            lam = 2.0 / big
        if not math.isfinite(dlnN) or not lam > 0.0:
            return ERR_SINGULAR
        for j in range(_NS):
            lnn[j] += lam * dln[j]
        lnN += lam * dlnN
        last_lambda = lam
        w[_W_LAM] = lam
    w[_W_LNNT] = lnN
    return ERR_NOT_CONVERGED


@njit
def _project_elements(w, x_out):
    """Make the current n satisfy every element balance to rounding: n_j <- n_j (1 + sum_i a_ij d_i).

    d solves [A diag(n) A^T] d = b - A n (the least change in ln n that closes the balances). Writes x_out.
    """
    mat = w[_W_MAT : _W_MAT + 36].reshape((6, 6))
    rhs = w[_W_RHS : _W_RHS + 6]
    n = w[_W_N : _W_N + _NS]
    for i in range(5):
        w[_W_SAVE + i] = rhs[i]
    ok = _build_and_solve(n, 0.0, 0.0, n, w, mat, rhs, False)
    total = 0.0
    for j in range(_NS):
        if n[j] > 0.0 and ok:
            f = _C1[j] * rhs[_E1[j]]
            if _E2[j] >= 0:
                f += _C2[j] * rhs[_E2[j]]
            n[j] *= 1.0 + f
        total += n[j]
    for j in range(_NS):
        x_out[j] = n[j] / total
    for i in range(5):
        rhs[i] = w[_W_SAVE + i]
    return ok


@njit
def _cold_solve(T_K, p_Pa, state, x_out, w):
    lnN = _cold_start(T_K, w)
    w[_W_LAM] = 0.0
    it = _iterate(p_Pa, lnN, MAX_ITER, TOLERANCE, w, state, x_out)
    if it < 0:
        state[5] = math.nan
        return it
    return max(it, 1)


@njit
def equilibrium_kernel(table, T_K, p_Pa, b, state, x_out):
    """Equilibrium mole fractions of the 12 product species at (T_K, p_Pa) for element amounts ``b``.

    Parameters
    ----------
    table : float64 array (n_species >= 12, 17)
        Property table; rows 0-11 are the product species (:func:`pmodes.thermo.species.species_table`).
    T_K : float
        Temperature [K]; converges over 600-3500 K (wider inputs are attempted).
    p_Pa : float
        Pressure [Pa].
    b : float64 array (5,)
        Element amounts C, H, O, N, Ar [mol, any scale, >= 0].
    state : float64 array (6,)
        Solver state (module docstring); used as warm start when valid, overwritten on success.
    x_out : float64 array (12,)
        Receives the mole fractions in :data:`SPECIES` order.

    Returns
    -------
    int
        Newton iterations (> 0) on success, residuals within :data:`TOLERANCE`; a negative ``ERR_*`` code on
        failure (``x_out`` then untouched, ``state`` marked invalid).
    """
    w = np.empty(_W_SIZE)
    m = _setup(table, T_K, p_Pa, b, w)
    if m < 0:
        return m
    lnN = _warm_start(p_Pa, state, m, w)
    if math.isfinite(lnN):
        w[_W_LAM] = 0.0
        it = _iterate(p_Pa, lnN, MAX_ITER, TOLERANCE, w, state, x_out)
        if it >= 0:
            return max(it, 1)
    return _cold_solve(T_K, p_Pa, state, x_out, w)


@njit
def _g_rt(table, j, T_K, lnT):
    """g°/RT of species j with ln T supplied (shared by several species at one temperature)."""
    o = 3 if T_K < table[j, 1] else 10
    return (
        table[j, o] * (1.0 - lnT)
        - T_K * (table[j, o + 1] / 2.0 + T_K * (table[j, o + 2] / 6.0 + T_K * (table[j, o + 3] / 12.0
                                                                              + T_K * table[j, o + 4] / 20.0)))
        + table[j, o + 5] / T_K
        - table[j, o + 6]
    )


@njit
def predict_state(table, state, T_old_K, p_old_Pa, T_new_K, p_new_Pa, x_prev):
    """Move a warm ``state`` from (T_old, p_old) to (T_new, p_new) keeping the major species fixed.

    Keeping the element potentials pi fixed (the plain warm start) shifts every mole fraction by
    exp(-Delta g°/RT - Delta ln p): ~3 % for N2 over a 20 K crank-angle step. Here pi is shifted instead so
    that one basis species per element keeps its mole fraction (Ar; N2; O2 when x_O2 > x_CO, else CO
    with CO2 (or H2 with H2O without carbon); H2O; CO2), which leaves an error of second order for the
    tracking Newton step. ``x_prev`` is the composition at (T_old, p_old). No-op on an invalid state.
    """
    if not math.isfinite(state[5]):
        return
    dlnp = math.log(p_new_Pa / p_old_Pa)
    lt0 = math.log(T_old_K)
    lt1 = math.log(T_new_K)
    d_ar = _g_rt(table, 11, T_old_K, lt0) - _g_rt(table, 11, T_new_K, lt1)
    d_n2 = _g_rt(table, 10, T_old_K, lt0) - _g_rt(table, 10, T_new_K, lt1)
    d_o2 = _g_rt(table, 7, T_old_K, lt0) - _g_rt(table, 7, T_new_K, lt1)
    d_h2o = _g_rt(table, 8, T_old_K, lt0) - _g_rt(table, 8, T_new_K, lt1)
    # d_x = g(T_new) - g(T_old) for the basis relations sum_i a_bi dpi_i = d g_b + d ln p
    d_ar = -d_ar
    d_n2 = -d_n2
    d_o2 = -d_o2
    d_h2o = -d_h2o
    has_c = math.isfinite(state[0])
    has_h = math.isfinite(state[1])
    has_o = math.isfinite(state[2])
    dpi_o = 0.0
    dpi_h = 0.0
    if has_o:
        if x_prev[7] >= x_prev[5] or not (has_c or has_h):
            dpi_o = 0.5 * (d_o2 + dlnp)
        elif has_c:
            d_co = _g_rt(table, 5, T_new_K, lt1) - _g_rt(table, 5, T_old_K, lt0)
            d_co2 = _g_rt(table, 9, T_new_K, lt1) - _g_rt(table, 9, T_old_K, lt0)
            dpi_o = d_co2 - d_co
        else:
            d_h2 = _g_rt(table, 3, T_new_K, lt1) - _g_rt(table, 3, T_old_K, lt0)
            dpi_h = 0.5 * (d_h2 + dlnp)
            dpi_o = d_h2o + dlnp - 2.0 * dpi_h
    if has_h and dpi_h == 0.0:
        dpi_h = 0.5 * (d_h2o + dlnp - dpi_o) if has_o else 0.0
    if has_c:
        d_co2 = _g_rt(table, 9, T_new_K, lt1) - _g_rt(table, 9, T_old_K, lt0)
        state[0] += d_co2 + dlnp - 2.0 * dpi_o
    if has_h:
        state[1] += dpi_h
    if has_o:
        state[2] += dpi_o
    if math.isfinite(state[3]):
        state[3] += 0.5 * (d_n2 + dlnp)
    if math.isfinite(state[4]):
        state[4] += d_ar + dlnp


@njit
def equilibrium_track_tol(table, T_K, p_Pa, b, state, x_out, n_iter, track_tolerance, project=True):
    """:func:`equilibrium_track` with the acceptance tolerance of the tracking steps as an argument.

    The engine's burned-gas elements need their radicals to ~1e-4 only, so they accept one Newton step at
    ``track_tolerance = 1e-4`` (quadratic convergence from a warm start one crank-angle step away). With
    ``project`` (the default) the accepted composition's element balances are closed to rounding by a linear
    projection; without it they hold to ``track_tolerance`` (relative), which saves a second linear solve.

    Does at most ``n_iter`` Newton iterations from the stored element potentials. When the residuals are then
    within :data:`TRACK_TOLERANCE` the result is accepted, its element balances are closed to rounding by a
    linear projection, and ``state`` is updated. Otherwise (or with no valid state) it continues to the full
    solve to :data:`TOLERANCE` (warm, then cold). Intended for small steps in T and p (an engine crank-angle
    step). Returns the total Newton iterations (> 0) or a negative code.
    """
    w = np.empty(_W_SIZE)
    m = _setup(table, T_K, p_Pa, b, w)
    if m < 0:
        return m
    lnN = _warm_start(p_Pa, state, m, w)
    if math.isfinite(lnN):
        w[_W_LAM] = 0.0
        it = _iterate(p_Pa, lnN, n_iter, track_tolerance, w, state, x_out)
        if it >= 0:
            if project and w[_W_RES] > TOLERANCE:
                _project_elements(w, x_out)
            return max(it, 1)
        if it == ERR_NOT_CONVERGED:
            # keep iterating from where the tracking steps left off
            it2 = _iterate(p_Pa, w[_W_LNNT], MAX_ITER, TOLERANCE, w, state, x_out)
            if it2 >= 0:
                return it2 + n_iter
    return _cold_solve(T_K, p_Pa, state, x_out, w)


@njit
def equilibrium_track(table, T_K, p_Pa, b, state, x_out, n_iter):
    """Cheap tracking update of an equilibrium from a warm ``state`` (arguments as :func:`equilibrium_kernel`).

    Does at most ``n_iter`` Newton iterations from the stored element potentials. When the residuals are then
    within :data:`TRACK_TOLERANCE` the result is accepted, its element balances are closed to rounding by a
    linear projection, and ``state`` is updated. Otherwise (or with no valid state) it continues to the full
    solve to :data:`TOLERANCE` (warm, then cold). Intended for small steps in T and p (an engine crank-angle
    step). Returns the total Newton iterations (> 0) or a negative code.
    """
    return equilibrium_track_tol(table, T_K, p_Pa, b, state, x_out, n_iter, TRACK_TOLERANCE)


@njit
def frozen_or_equilibrium(table, T_K, p_Pa, b, state, x_out):
    """Engine burned-gas composition: equilibrium at max(T_K, :data:`FREEZE_TEMPERATURE_K`) and p_Pa.

    Uses :func:`equilibrium_track` (2 tracking iterations) so repeated calls along a cycle are cheap. Returns
    the iteration count (> 0) or a negative code, as :func:`equilibrium_kernel`.
    """
    T_eff = T_K if T_K > FREEZE_TEMPERATURE_K else FREEZE_TEMPERATURE_K
    return equilibrium_track(table, T_eff, p_Pa, b, state, x_out, 2)


_ERROR_TEXT = {
    ERR_INPUT: "invalid input",
    ERR_ELEMENTS: "element amounts admit no gaseous solution (all zero, or C > O)",
    ERR_NOT_CONVERGED: f"no convergence in {MAX_ITER} Newton iterations",
    ERR_SINGULAR: "singular Newton matrix",
}


def _check_number(field: str, value, low: float, high: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < low or v > high:
        raise ValueError(f"{field} must be finite and within [{low:g}, {high:g}], got {value!r}")
    return v


def element_vector(elements) -> np.ndarray:
    """Convert a mapping {"C", "H", "O", "N", "Ar": atom amount} (missing keys = 0) to the (5,) vector ``b``.

    Raises ``ValueError`` naming the key and value for an unknown element, a NaN/inf or a negative amount,
    or when all amounts are zero.
    """
    b = np.zeros(N_ELEMENTS)
    for key, value in dict(elements).items():
        if key not in ELEMENTS:
            raise ValueError(f"elements: unknown element {key!r} (value {value!r}); expected one of {ELEMENTS}")
        b[ELEMENTS.index(key)] = _check_number(f"elements[{key!r}]", value, 0.0, 1e300)
    if not b.sum() > 0.0:
        raise ValueError(f"elements: at least one amount must be positive, got {dict(elements)!r}")
    return b


def _state_text(T_K, p_Pa, b) -> str:
    els = ", ".join(f"{e}={v:.6g}" for e, v in zip(ELEMENTS, b))
    return f"T = {T_K:.6g} K, p = {p_Pa:.6g} Pa, elements {{{els}}}"


def equilibrium(T_K, p_Pa, elements, table=None) -> dict:
    """Equilibrium mole fractions of H, O, N, H2, OH, CO, NO, O2, H2O, CO2, N2, Ar at T and p.

    Parameters
    ----------
    T_K : float
        Temperature [K], 600-3500 (no freezing is applied here; see :func:`frozen_or_equilibrium`).
    p_Pa : float
        Pressure [Pa], 1e3-1e8.
    elements : mapping
        Atom amounts of "C", "H", "O", "N", "Ar" (any scale; missing keys are 0).
    table : array, optional
        Property table (default: the embedded GRI-Mech 3.0 products).

    Returns
    -------
    dict
        Species name -> mole fraction (sums to 1; element ratios conserved to < 1e-10).

    Raises
    ------
    ValueError
        For NaN, negative or out-of-range inputs (the message names the field and value).
    EquilibriumError
        When no solution is found or none exists (message states T, p and the elements).
    """
    T = _check_number("T_K", T_K, T_MIN_K, T_MAX_K)
    p = _check_number("p_Pa", p_Pa, P_MIN_PA, P_MAX_PA)
    b = element_vector(elements)
    tab = _DEFAULT_TABLE if table is None else np.ascontiguousarray(table, dtype=np.float64)
    x = np.zeros(N_PRODUCT_SPECIES)
    code = equilibrium_kernel(tab, T, p, b, new_state(), x)
    if code < 0:
        raise EquilibriumError(f"equilibrium failed ({_ERROR_TEXT.get(code, code)}) at {_state_text(T, p, b)}")
    return dict(zip(SPECIES, (float(v) for v in x)))


_DEFAULT_TABLE = species_table(None)
