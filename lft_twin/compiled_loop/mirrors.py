"""Compiled mirrors of the controller's and the plant's per-tick updates, for the compiled loop.

Each function computes exactly its readable reference's arithmetic, operation for operation and in
the same order (numba without ``fastmath`` keeps IEEE semantics and calls the same libm), so the
compiled loop reproduces the readable loop bit for bit; ``tests/test_compiled_loop.py`` holds each
mirror to its reference on random inputs with ``==``. State and parameters travel in flat float
arrays whose layouts are the ``*_SIZE`` index constants below; :mod:`lft_twin.compiled_loop.bridge`
fills them from the Python objects and writes the state back.

References: :meth:`controllers.labview_pid.LabviewPid.update`,
:meth:`lft_twin.plant.pneumatics.PneumaticChain.step`, :meth:`lft_twin.plant.sensors.LoadCell.measure`,
:func:`lft_twin.plant.sensors.quantise_adc`, :func:`lft_twin.plant.sensors.quantise_dac`,
:meth:`lft_twin.plant.thermal.SampleThermal.step`.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from lft_twin.constants import ATM_PA

# ---------------------------------------------------------------------------------------- PID
# state (PidState's floats and flags)
PS_INTEGRAL, PS_DERIVATIVE, PS_PROPORTIONAL, PS_PREV_ERROR, PS_PREV_SP, PS_PREV_PV, PS_OUTPUT, PS_MANUAL, \
    PS_MANUAL_OUT, PS_INITIALIZED = range(10)
PID_STATE_SIZE = 10
# parameters (PidParams, with Ti and Td in seconds as LabviewPid.update computes them)
PP_KC, PP_TI_S, PP_TD_S, PP_BETA, PP_GAMMA, PP_ALPHA, PP_LINEARITY, PP_SP_LOW, PP_SP_HIGH, PP_OUT_LOW, \
    PP_OUT_HIGH, PP_NONLINEAR_K = range(12)
PID_PARAM_SIZE = 12


@numba.njit(cache=True, nogil=True)
def _pid_shape(x, p):  # pragma: no cover - compiled
    lin = p[PP_LINEARITY]
    if lin == 1.0:
        return x
    rng = p[PP_SP_HIGH] - p[PP_SP_LOW]
    return x * (lin + (1.0 - lin) * abs(x) / rng)


@numba.njit(cache=True, nogil=True)
def _pid_clamp(u, p):  # pragma: no cover - compiled
    return min(max(u, p[PP_OUT_LOW]), p[PP_OUT_HIGH])


@numba.njit(cache=True, nogil=True)
def pid_update(s, p, setpoint, pv, dt):  # pragma: no cover - compiled
    """One sample of PID Advanced.vi: :meth:`LabviewPid.update` without its argument checks (the
    loop passes finite values and ``dt > 0``). ``s``: state, ``p``: parameters. Returns u, V."""
    sp = setpoint
    e = _pid_shape(sp - pv, p)
    eb = _pid_shape(p[PP_BETA] * sp - pv, p)
    ed = p[PP_GAMMA] * sp - pv
    if s[PS_INITIALIZED] != 0.0:
        e_prev = s[PS_PREV_ERROR]
        ed_prev = p[PP_GAMMA] * s[PS_PREV_SP] - s[PS_PREV_PV]
        ud_prev = s[PS_DERIVATIVE]
    else:
        e_prev = e
        ed_prev = ed
        ud_prev = 0.0
    kc = p[PP_KC]
    up = kc * eb
    td = p[PP_TD_S]
    if td > 0.0:
        a_td = p[PP_ALPHA] * td
        ud = (a_td * ud_prev + kc * td * (ed - ed_prev)) / (a_td + dt)
    else:
        ud = 0.0
    ti = p[PP_TI_S]
    if s[PS_MANUAL] != 0.0:
        u = _pid_clamp(s[PS_MANUAL_OUT], p)
        ui = (u - up - ud) if ti > 0.0 else 0.0
    else:
        if ti > 0.0:
            if p[PP_LINEARITY] < 1.0:
                rng = p[PP_SP_HIGH] - p[PP_SP_LOW]
                weight = 1.0 / (1.0 + p[PP_NONLINEAR_K] * e * e / (rng * rng))
            else:
                weight = 1.0
            ui = s[PS_INTEGRAL] + (kc / ti) * 0.5 * (e + e_prev) * dt * weight
            if up + ui > p[PP_OUT_HIGH]:
                ui = p[PP_OUT_HIGH] - up
            elif up + ui < p[PP_OUT_LOW]:
                ui = p[PP_OUT_LOW] - up
        else:
            ui = 0.0
        u = _pid_clamp(up + ui + ud, p)
    s[PS_INTEGRAL] = ui
    s[PS_DERIVATIVE] = ud
    s[PS_PROPORTIONAL] = up
    s[PS_PREV_ERROR] = e
    s[PS_PREV_SP] = sp
    s[PS_PREV_PV] = pv
    s[PS_OUTPUT] = u
    s[PS_INITIALIZED] = 1.0
    return u


def pid_params(pid) -> np.ndarray:
    """Parameter array of a :class:`~controllers.labview_pid.LabviewPid` with its gains in use."""
    from lft_twin.controllers import labview_pid as lp

    p, g = pid.params, pid.state.gains
    out = np.zeros(PID_PARAM_SIZE)
    out[PP_KC] = g.kc_v_per_n
    out[PP_TI_S] = g.ti_min * lp._S_PER_MIN
    out[PP_TD_S] = g.td_min * lp._S_PER_MIN
    out[PP_BETA] = p.beta
    out[PP_GAMMA] = p.gamma
    out[PP_ALPHA] = p.alpha
    out[PP_LINEARITY] = p.linearity
    out[PP_SP_LOW] = p.setpoint_low_n
    out[PP_SP_HIGH] = p.setpoint_high_n
    out[PP_OUT_LOW] = p.output_low_v
    out[PP_OUT_HIGH] = p.output_high_v
    out[PP_NONLINEAR_K] = lp._NONLINEAR_INTEGRAL_K
    return out


def pid_state_into(s: np.ndarray, pid) -> None:
    """Copy a PID's state into the array ``s``."""
    st = pid.state
    s[PS_INTEGRAL] = st.integral_v
    s[PS_DERIVATIVE] = st.derivative_v
    s[PS_PROPORTIONAL] = st.proportional_v
    s[PS_PREV_ERROR] = st.prev_error_n
    s[PS_PREV_SP] = st.prev_setpoint_n
    s[PS_PREV_PV] = st.prev_pv_n
    s[PS_OUTPUT] = st.output_v
    s[PS_MANUAL] = 1.0 if st.manual else 0.0
    s[PS_MANUAL_OUT] = st.manual_output_v
    s[PS_INITIALIZED] = 1.0 if st.initialized else 0.0


def pid_state_from(s: np.ndarray, pid) -> None:
    """Write the array ``s`` back into a PID's state (the mode flags are not changed by updates)."""
    st = pid.state
    st.integral_v = float(s[PS_INTEGRAL])
    st.derivative_v = float(s[PS_DERIVATIVE])
    st.proportional_v = float(s[PS_PROPORTIONAL])
    st.prev_error_n = float(s[PS_PREV_ERROR])
    st.prev_setpoint_n = float(s[PS_PREV_SP])
    st.prev_pv_n = float(s[PS_PREV_PV])
    st.output_v = float(s[PS_OUTPUT])
    st.initialized = bool(s[PS_INITIALIZED])


# ----------------------------------------------------------------------------------- pneumatics
# state (PneumaticState)
NS_SETPOINT, NS_REGULATOR, NS_RATE, NS_CHAMBER, NS_LAST_CMD = range(5)
PNEU_STATE_SIZE = 5
# parameters (PneumaticChain's precomputed constants, the transition of its sub-step, the flow laws)
NP_FS_V, NP_PA_PER_V, NP_DB_PA, NP_HMAX, NP_PSUP, NP_AREA, NP_V0, NP_STROKE, NP_ALPHA_M, NP_RT_IN, NP_RT_OUT, \
    NP_FEED_ON, NP_RELIEF_ON, NP_H, NP_F11, NP_F12, NP_F21, NP_F22 = range(18)
NP_CO_SIZE = 6  # (K, b, 1/(1-b), m, r_lam, g_lam) of each flow law
NP_CO_IN = 18  # the feed's flow law, NP_CO_SIZE entries
NP_CO_EX = NP_CO_IN + NP_CO_SIZE  # the exhaust's
PNEU_PARAM_SIZE = NP_CO_EX + NP_CO_SIZE


@numba.njit(cache=True, nogil=True)
def _flow(p1, p2, co, o):  # pragma: no cover - compiled
    k = co[o]
    b = co[o + 1]
    inv1mb = co[o + 2]
    mi = co[o + 3]
    r_lam = co[o + 4]
    g_lam = co[o + 5]
    r = p2 / p1
    if r <= b:
        return k * p1, k, 0.0
    if r <= r_lam:
        s = (r - b) * inv1mb
        q = 1.0 - s * s
        phi = q ** mi
        dphi = -2.0 * mi * phi / q * s * inv1mb
        return k * p1 * phi, k * (phi - r * dphi), k * dphi
    g = k * g_lam
    return g * (p1 - p2), g, -g


@numba.njit(cache=True, nogil=True)
def pneumatic_step(st, c, dt_s, cmd_v, piston_pos_m, piston_vel_m_per_s):  # pragma: no cover - compiled
    """:meth:`PneumaticChain.step` without its argument checks, for a ``dt_s`` whose sub-step is
    ``c[NP_H]`` (the bridge sets the transition for the loop's period). Returns False (and changes
    nothing) when an input is outside the range the readable step accepts, so the caller can let
    the readable step raise its error."""
    if not (0.0 < dt_s < 1.0e3):
        return False
    if not (-1.0e6 < cmd_v < 1.0e6 and -1.0e3 < piston_pos_m < 1.0e3 and -1.0e3 < piston_vel_m_per_s < 1.0e3):
        return False
    st[NS_LAST_CMD] = cmd_v
    fs = c[NP_FS_V]
    u = cmd_v if cmd_v < fs else fs
    r = u * c[NP_PA_PER_V] if u > 0.0 else 0.0
    if abs(r - st[NS_SETPOINT]) > c[NP_DB_PA]:
        st[NS_SETPOINT] = r
    else:
        r = st[NS_SETPOINT]
    hmax = c[NP_HMAX]
    n = 1 if dt_s <= hmax * (1.0 + 1e-9) else int(math.ceil(dt_s / hmax - 1e-9))
    h = dt_s / n
    if h != c[NP_H]:
        return False
    f11 = c[NP_F11]
    f12 = c[NP_F12]
    f21 = c[NP_F21]
    f22 = c[NP_F22]
    psup = c[NP_PSUP]
    area = c[NP_AREA]
    v0 = c[NP_V0]
    stroke = c[NP_STROKE]
    alpha_m = c[NP_ALPHA_M]
    rt_in = c[NP_RT_IN]
    rt_out = c[NP_RT_OUT]
    feed_on = c[NP_FEED_ON] != 0.0
    relief_on = c[NP_RELIEF_ON] != 0.0
    xr = st[NS_REGULATOR]
    vr = st[NS_RATE]
    p = st[NS_CHAMBER]
    x = piston_pos_m if piston_pos_m > 0.0 else 0.0
    if x > stroke:
        x = stroke
    vol = v0 + area * x
    vel = piston_vel_m_per_s
    for _ in range(n):
        e = xr - r
        xr = r + f11 * e + f12 * vr
        vr = f21 * e + f22 * vr
        if xr < 0.0:
            xr = 0.0
            if vr < 0.0:
                vr = 0.0
        elif xr > psup:
            xr = psup
            if vr > 0.0:
                vr = 0.0
        if vel != 0.0:
            x += vel * h
            if x < 0.0:
                x = 0.0
            elif x > stroke:
                x = stroke
            vol_b = v0 + area * x
            if vol_b != vol:
                p *= (vol / vol_b) ** alpha_m
                vol = vol_b
        pr = xr + ATM_PA
        if pr > p:
            if feed_on:
                m, _d1, d2 = _flow(pr, p, c, NP_CO_IN)
                cc = rt_in / vol
                p += h * cc * m / (1.0 - h * cc * d2)
                if p > pr:
                    p = pr
        elif p > pr and relief_on:
            m, d1, _d2 = _flow(p, pr, c, NP_CO_EX)
            cc = rt_out / vol
            p -= h * cc * m / (1.0 + h * cc * d1)
            if p < pr:
                p = pr
    st[NS_REGULATOR] = xr
    st[NS_RATE] = vr
    st[NS_CHAMBER] = p
    return True


@numba.njit(cache=True, nogil=True)
def pneumatic_force(st, c):  # pragma: no cover - compiled
    """:attr:`PneumaticChain.force_n`, N."""
    g = st[NS_CHAMBER] - ATM_PA
    return g * c[NP_AREA] if g > 0.0 else 0.0


def pneumatic_params(chain, period_s: float) -> np.ndarray:
    """Parameter array of a :class:`~lft_twin.plant.pneumatics.PneumaticChain` stepped every
    ``period_s`` (s); sets the chain's own cached transition for that sub-step as its step would."""
    hmax = chain._hmax_s
    n = 1 if period_s <= hmax * (1.0 + 1e-9) else math.ceil(period_s / hmax - 1e-9)
    h = period_s / n
    if h != chain._h_s:
        chain._phi = chain._transition(h)
        chain._h_s = h
    c = np.zeros(PNEU_PARAM_SIZE)
    c[NP_FS_V] = chain._fs_v
    c[NP_PA_PER_V] = chain._pa_per_v
    c[NP_DB_PA] = chain._db_pa
    c[NP_HMAX] = hmax
    c[NP_PSUP] = chain._psup_pa
    c[NP_AREA] = chain._area_m2
    c[NP_V0] = chain._v0_m3
    c[NP_STROKE] = chain._stroke_m
    c[NP_ALPHA_M] = chain._alpha_m
    c[NP_RT_IN] = chain._rt_in
    c[NP_RT_OUT] = chain._rt_out
    c[NP_FEED_ON] = 1.0 if chain._feed_on else 0.0
    c[NP_RELIEF_ON] = 1.0 if chain._relief_on else 0.0
    c[NP_H] = h
    c[NP_F11], c[NP_F12], c[NP_F21], c[NP_F22] = chain._phi
    c[NP_CO_IN:NP_CO_IN + NP_CO_SIZE] = chain._co_in
    c[NP_CO_EX:NP_CO_EX + NP_CO_SIZE] = chain._co_ex
    return c


def pneumatic_state_into(st: np.ndarray, chain) -> None:
    """Copy a chain's state into ``st``."""
    s = chain.state
    st[NS_SETPOINT] = s.setpoint_gauge_pa
    st[NS_REGULATOR] = s.regulator_gauge_pa
    st[NS_RATE] = s.regulator_rate_pa_per_s
    st[NS_CHAMBER] = s.chamber_abs_pa
    st[NS_LAST_CMD] = s.last_cmd_v


def pneumatic_state_from(st: np.ndarray, chain) -> None:
    """Write ``st`` back into a chain's state."""
    s = chain.state
    s.setpoint_gauge_pa = float(st[NS_SETPOINT])
    s.regulator_gauge_pa = float(st[NS_REGULATOR])
    s.regulator_rate_pa_per_s = float(st[NS_RATE])
    s.chamber_abs_pa = float(st[NS_CHAMBER])
    s.last_cmd_v = float(st[NS_LAST_CMD])


# ------------------------------------------------------------------------- load cells and the DAQ
# load-cell parameters
LC_CAPACITY, LC_NONLINEARITY, LC_NOISE_SD, LC_OVERLOAD = range(4)
LOAD_CELL_PARAM_SIZE = 4


def load_cell_params(cell) -> np.ndarray:
    """Parameter array of a :class:`~lft_twin.plant.sensors.LoadCell`."""
    return np.array([cell._cap, cell._nl, cell._sd, cell._ovl])


@numba.njit(cache=True, nogil=True)
def load_cell_measure(c, true_force_n, z):  # pragma: no cover - compiled
    """:meth:`LoadCell.measure` with the noise draw ``z`` (a standard normal) given."""
    f = true_force_n
    cap = c[LC_CAPACITY]
    a = abs(f)
    if a >= cap:
        err = 0.0
    else:
        err = 4.0 * c[LC_NONLINEARITY] * f * (1.0 - a / cap)
    y = f + err
    sd = c[LC_NOISE_SD]
    if sd > 0.0:
        y += sd * z
    ovl = c[LC_OVERLOAD]
    if y > ovl:
        return ovl
    if y < -ovl:
        return -ovl
    return y


@numba.njit(cache=True, nogil=True)
def quantise_adc(volts, range_v):  # pragma: no cover - compiled
    """:func:`lft_twin.plant.sensors.quantise_adc` at 16 bits (Python's ``round``: half to even)."""
    half = 32768.0
    lsb = 2.0 * range_v / 65536.0
    code = np.rint(volts / lsb)
    if code > half - 1.0:
        code = half - 1.0
    elif code < -half:
        code = -half
    return code * lsb


@numba.njit(cache=True, nogil=True)
def quantise_dac(volts, lo, hi):  # pragma: no cover - compiled
    """:func:`lft_twin.plant.sensors.quantise_dac` at 16 bits over ``[lo, hi]`` V."""
    n = 65536.0
    lsb = (hi - lo) / n
    code = np.rint((volts - lo) / lsb)
    if code > n - 1.0:
        code = n - 1.0
    elif code < 0.0:
        code = 0.0
    return lo + code * lsb


# -------------------------------------------------------------------------------------- thermal
TH_AMBIENT, TH_PARTITION, TH_P00, TH_P01, TH_P10, TH_P11, TH_G0, TH_G1 = range(8)
THERMAL_PARAM_SIZE = 8


def thermal_params(model) -> np.ndarray:
    """Parameter array of a :class:`~lft_twin.plant.thermal.SampleThermal` (its one-period transition)."""
    p, g = model._phi, model._gam
    return np.array([model.ambient_c, model.params.heat_partition, p[0, 0], p[0, 1], p[1, 0], p[1, 1], g[0], g[1]])


@numba.njit(cache=True, nogil=True)
def thermal_step(temps, c, friction_power_w):  # pragma: no cover - compiled
    """:meth:`SampleThermal.step`: ``temps = [layer_c, bulk_c]`` advanced one period, degC."""
    amb = c[TH_AMBIENT]
    q = c[TH_PARTITION] * max(friction_power_w, 0.0)
    x0 = temps[0] - amb
    x1 = temps[1] - amb
    temps[0] = amb + c[TH_P00] * x0 + c[TH_P01] * x1 + c[TH_G0] * q
    temps[1] = amb + c[TH_P10] * x0 + c[TH_P11] * x1 + c[TH_G1] * q
