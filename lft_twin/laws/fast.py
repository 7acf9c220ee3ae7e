"""Compiled fast paths of the per-node updates the co-simulation loop runs at the friction rate.

Each function computes the expression of its readable reference (named in its docstring) in
compiled passes over the nodes, without numpy's temporaries; ``tests/test_fast_paths.py`` holds
each to its reference (same numbers to 1e-13 relative, the round-off of the libm calls). The
friction law and the friction memory have a scalar form and a vector form that calls glibc's
four-wide libmvec functions (:mod:`lft_twin.laws.vector_math`); the loops use the vector form
where the machine can. Compiled on first use and cached on disk (numba ``cache=True``), like the
contact kernel.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from lft_twin.laws.vector_math import AVAILABLE as VECTOR_MATH
from lft_twin.laws.vector_math import WIDTH, vexp4, vexpm14, vlog4


@numba.njit(cache=True, nogil=True)
def relax_speed_scalar(state_m_per_s, speed_m_per_s, period_over_memory_per_m):  # pragma: no cover - compiled
    """Friction memory in place: ``state += (|v| - state) (1 - exp(-|v| dt / D))`` per node.

    Reference: :meth:`lft_twin.components.FrictionLawComponent.update` (numpy form). The speeds
    are the kernel's node slip speeds (``>= 0``); ``period_over_memory_per_m`` is dt / D, 1/(m/s).
    """
    for i in range(state_m_per_s.shape[0]):
        v = speed_m_per_s[i]
        w = -math.expm1(-v * period_over_memory_per_m)
        state_m_per_s[i] += (v - state_m_per_s[i]) * w


@numba.njit(cache=True, nogil=True)
def relax_speed_vector(state_m_per_s, speed_m_per_s, period_over_memory_per_m):  # pragma: no cover - compiled
    """:func:`relax_speed_scalar` with libmvec's four-wide ``expm1`` (:mod:`lft_twin.laws.vector_math`)."""
    n = state_m_per_s.shape[0]
    w = np.empty(n)
    for i in range(n):
        w[i] = -speed_m_per_s[i] * period_over_memory_per_m
    m = n - n % WIDTH
    for i in range(0, m, WIDTH):
        vexpm14(w, w, i)
    for i in range(m, n):
        w[i] = math.expm1(w[i])
    for i in range(n):
        state_m_per_s[i] += (speed_m_per_s[i] - state_m_per_s[i]) * -w[i]


@numba.njit(cache=True, nogil=True)
def savkoor_mu_scalar(out, speed_m_per_s, pressure_pa, temp_c, mu_s, mu_max, h, v_max_m_per_s, p0_pa, k,
                      v_min_m_per_s, p_min_pa, c_temp_per_k, t_ref_c):  # pragma: no cover - compiled
    """The modified Savkoor law (eq 5-2) of every node into ``out``, at one temperature ``temp_c``.

    Reference: :meth:`lft_twin.laws.friction.Savkoor.mu` (same symbols and regularisation).
    """
    temp_factor = max(1.0 + c_temp_per_k * (temp_c - t_ref_c), 0.0)
    for i in range(out.shape[0]):
        v_eff = max(abs(speed_m_per_s[i]), v_min_m_per_s)
        p_eff = max(pressure_pa[i], p_min_pa)
        ln_ratio = math.log(v_eff / v_max_m_per_s)
        bell = mu_s + (mu_max - mu_s) * math.exp(-(h * ln_ratio) ** 2)
        out[i] = temp_factor * (p_eff / p0_pa) ** (-k) * bell


@numba.njit(cache=True, nogil=True)
def savkoor_mu_vector(out, speed_m_per_s, pressure_pa, temp_c, mu_s, mu_max, h, v_max_m_per_s, p0_pa, k,
                      v_min_m_per_s, p_min_pa, c_temp_per_k, t_ref_c):  # pragma: no cover - compiled
    """:func:`savkoor_mu_scalar` in passes over the nodes with libmvec's four-wide ``log`` and
    ``exp`` (:mod:`lft_twin.laws.vector_math`); the pressure factor as ``exp(-k log(p / p0))``."""
    n = out.shape[0]
    pf = np.empty(n)
    temp_factor = max(1.0 + c_temp_per_k * (temp_c - t_ref_c), 0.0)
    for i in range(n):
        out[i] = max(abs(speed_m_per_s[i]), v_min_m_per_s) / v_max_m_per_s
        pf[i] = max(pressure_pa[i], p_min_pa) / p0_pa
    m = n - n % WIDTH
    for i in range(0, m, WIDTH):
        vlog4(out, out, i)
        vlog4(pf, pf, i)
    for i in range(m, n):
        out[i] = math.log(out[i])
        pf[i] = math.log(pf[i])
    for i in range(n):
        x = h * out[i]
        out[i] = -(x * x)
        pf[i] = -k * pf[i]
    for i in range(0, m, WIDTH):
        vexp4(out, out, i)
        vexp4(pf, pf, i)
    for i in range(m, n):
        out[i] = math.exp(out[i])
        pf[i] = math.exp(pf[i])
    for i in range(n):
        out[i] = temp_factor * pf[i] * (mu_s + (mu_max - mu_s) * out[i])


#: The friction memory's update as the loops call it: the vector form where libmvec is usable
#: (:data:`lft_twin.laws.vector_math.AVAILABLE`), else the scalar one.
relax_speed = relax_speed_vector if VECTOR_MATH else relax_speed_scalar
#: The Savkoor law's fast path as the loops call it (vector or scalar, as :data:`relax_speed`).
savkoor_mu_into = savkoor_mu_vector if VECTOR_MATH else savkoor_mu_scalar


# ------------------------------------------------------------------------------------------ wear
@numba.njit(cache=True, nogil=True)
def abrasive_pressure_into(out, pressure_pa, local_x_m, x_body_m, regions_m):  # pragma: no cover - compiled
    """Node pressure where the node is over an abrasive region, else 0, into ``out`` (Pa); returns
    whether any node presses. ``regions_m``: ``(R, 2)`` start and end of each abrasive region, m.

    Reference: ``np.where(WearComponent._abrasive(x), pressure, 0)`` and ``np.any(p > 0)``.
    """
    any_pressed = False
    for i in range(out.shape[0]):
        x = x_body_m + local_x_m[i]
        on = False
        for r in range(regions_m.shape[0]):
            if x >= regions_m[r, 0] and x <= regions_m[r, 1]:
                on = True
                break
        p = pressure_pa[i] if on else 0.0
        out[i] = p
        if p > 0.0:
            any_pressed = True
    return any_pressed


@numba.njit(cache=True, nogil=True)
def semi_empirical_rate_into(out, pressure_pa, speed_m_per_s, node_area_m2, total_area_m2, k_over_h, c1,
                             slip_factor, c3, pa_per_unit, m_per_s_per_unit, mg_per_m_per_unit):  # pragma: no cover
    """Node mass-loss rate of the semi-empirical law (eq 5-5, 5-13/5-14) into ``out``, mg/s;
    ``slip_factor`` is ``slip_ratio ** C2``.

    Reference: :meth:`lft_twin.laws.wear.SemiEmpirical.mass_rate_mg_per_s` (same expression).
    """
    for i in range(out.shape[0]):
        p = max(pressure_pa[i], 0.0)
        v = abs(speed_m_per_s[i])
        if p > 0.0 and v > 0.0:
            law = k_over_h * (p / pa_per_unit) ** c1 * slip_factor * (v / m_per_s_per_unit) ** c3
            out[i] = law * mg_per_m_per_unit * v * (node_area_m2[i] / total_area_m2)
        else:
            out[i] = 0.0


@numba.njit(cache=True, nogil=True)
def mean_of(values):  # pragma: no cover - compiled
    """Mean of an array, summed in index order (one rounding order for both loops)."""
    s = 0.0
    for i in range(values.shape[0]):
        s += values[i]
    return s / values.shape[0]


@numba.njit(cache=True, nogil=True)
def wear_apply(dm_mg, wear_depth_m, density_kg_m3, node_area_m2, thickness_m, min_left_m, k_new, c_new, k_new_total,
               node_k, node_c, prm, i_max_pen, max_strain, pressing_mass_kg):  # pragma: no cover - compiled
    """Recede every node by the mass ``dm_mg`` (mg per node) and stiffen its bed: the body of
    :meth:`lft_twin.components.WearComponent._apply`. Returns ``(loss_mg, thinnest_m, omega_rad_s)``;
    a ``thinnest_m`` below ``min_left_m`` means worn through, and then the bed is left as it was.
    """
    n = dm_mg.shape[0]
    loss = 0.0
    thinnest = math.inf
    for i in range(n):
        wear_depth_m[i] += dm_mg[i] * 1e-6 / (density_kg_m3 * node_area_m2[i])
        left = thickness_m - wear_depth_m[i]
        if left < thinnest:
            thinnest = left
        loss += dm_mg[i]
    if thinnest < min_left_m:
        return loss, thinnest, 0.0
    k_total = 0.0
    for i in range(n):
        node_k[i] = k_new[i] * (thickness_m / (thickness_m - wear_depth_m[i]))
        k_total += node_k[i]
    f = math.sqrt(k_total / k_new_total)
    for i in range(n):
        node_c[i] = c_new[i] * f
    prm[i_max_pen] = max_strain * thinnest
    return loss, thinnest, math.sqrt(k_total / pressing_mass_kg)
