"""Delta ASD-A2-2023 servo drive and ECMA 2 kW motor driving the LFT carriage.

Drive train (REFERENCE.md section 1): the motor turns the rotating ball nut through a 1:1
HTD 5M belt; the 25 mm-lead screw is fixed at both ends, so for a rigid screw the carriage
moves ``x = lead * nut_angle / (2 pi)`` and the motor angle is ``belt_ratio * nut_angle``.
Ideal (lossless) conversion: carriage force = ``2 pi belt_ratio / lead`` * motor torque.

What is modelled:

- :func:`plan_scurve`: the drive's internal position command (PR mode) from rest to rest:
  trapezoidal speed with the corners smoothed by an S-curve time, as ASD-A2 P1-34/P1-35/P1-36
  do; sampled reference position and speed of the carriage.
- :func:`drive_torque_nm` (numba): one sample of the cascaded loops, P position loop (KPP,
  P2-00) with speed feed-forward (P2-02) -> PI speed loop in motor rad/s (KVP P2-04, KVI
  P2-06) -> torque command clamped to the torque limit with integrator anti-windup.
  :func:`drive_torque_reference` is the same maths in plain Python, for tests.

Not modelled: current loop and PWM (torque follows the command within the sample), notch
and low-pass filters, auto-tuning, gain switching, friction/efficiency of screw and belt
(plant side), the encoder quantisation (see :class:`lft_twin.plant.sensors.Encoder`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from lft_twin.errors import check_range

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class ServoParams:
    """Motor, drive train and drive-parameter set.

    Attributes
    ----------
    rated_torque_nm : float
        Motor rated (continuous) torque, N m. 6.37 N m: REFERENCE.md section 1 (2 kW at
        3000 rpm gives 2000 / (3000 * 2 pi / 60) = 6.366 N m, consistent). Delta datasheet not
        found in the search corpus: unconfirmed.
    peak_torque_nm : float
        Motor peak torque, N m. 19.1 N m (3 x rated): REFERENCE.md section 1, unconfirmed
        against a Delta datasheet (the comparable Yaskawa SGMSH-20 2 kW motor lists 6.36 /
        19.1 N m, 3000 / 5000 rpm).
    rated_speed_rpm : float
        Rated speed, rpm. 3000: REFERENCE.md section 1.
    max_speed_rpm : float
        Maximum motor speed, rpm. 5000: REFERENCE.md section 1 (dissertation 3.2.3.2).
    rotor_inertia_kg_m2 : float
        Rotor moment of inertia, kg m^2. 4.5e-4 "about", REFERENCE.md section 1; unconfirmed.
    belt_ratio : float
        Motor revolutions per ball-nut revolution, 1. 1.0: REFERENCE.md section 1 (36T/36T).
    lead_m : float
        Ball-screw lead, m. 0.025: REFERENCE.md section 1.
    kpp_per_s : float
        Position loop gain KPP, 1/s (ASD-A2 P2-00, unit rad/s; position-loop bandwidth
        KPP / (2 pi) Hz). 35: factory default of P2-00 (confirmed for the ASDA-A manual,
        P2-00 default 35 rad/s; assumed unchanged on the A2 and on the rig).
    kvp_rad_per_s : float
        Speed loop gain KVP, rad/s (ASD-A2 P2-04): the speed-loop bandwidth when the inertia
        ratio P1-37 is right. The drive forms torque = KVP * J_sys * speed error with
        J_sys = (1 + P1-37) * J_motor (ASDA speed-loop block diagram). 500: recalled ASD-A2
        factory default, assumed (the rig's tuned values are not in the dissertation).
    kvi_rad_per_s : float
        Speed integral compensation KVI, rad/s (ASD-A2 P2-06), taken as the corner frequency
        of the PI: torque = J_sys * KVP * (e + KVI * integral(e dt)). 100: recalled factory
        default, assumed; the exact scaling of P2-06 inside the drive is not confirmed.
    vff : float
        Speed feed-forward of the position loop, fraction of the reference speed, 1 (ASD-A2
        P2-02, position feed-forward gain, %). 0.5: ASDA-A default (5000 x 0.0001), assumed
        for the A2.
    inertia_ratio : float
        Load to motor inertia ratio J_load / J_motor as set in P1-37, 1. 1.0 assumed (carriage
        of order 15-30 kg reflects 2.4e-4 to 4.7e-4 kg m^2 through the 25 mm lead, plus nut,
        bearing shaft and pulleys).
    speed_loop_period_s : float
        Sample period of the speed loop, s. 1e-4 assumed (the drive's internal rate is not
        documented in the material at hand; servo drives of this class run the speed loop
        at 4 to 16 kHz).
    accel_time_s : float
        Acceleration time, s, ASD-A2 P1-34 (TACC), defined by Delta as the time from 0 to
        the rated speed (3000 rpm); see :meth:`ramp_time_s`. 0.2 assumed (recalled factory
        default 200 ms; the rig's setting "is set in the drive software", not given).
    decel_time_s : float
        Deceleration time, s, ASD-A2 P1-35 (TDEC), rated speed to 0. 0.2 assumed as above.
    s_curve_time_s : float
        S-curve smoothing time, s, ASD-A2 P1-36 (TSL). 0.05 assumed (factory default 0
        disables the S-curve; a small smoothing is typical for a long carriage).
    torque_limit_nm : float or None
        Drive torque limit, N m; None means the motor peak torque.
    """

    rated_torque_nm: float = 6.37
    peak_torque_nm: float = 19.1
    rated_speed_rpm: float = 3000.0
    max_speed_rpm: float = 5000.0
    rotor_inertia_kg_m2: float = 4.5e-4
    belt_ratio: float = 1.0
    lead_m: float = 0.025
    kpp_per_s: float = 35.0
    kvp_rad_per_s: float = 500.0
    kvi_rad_per_s: float = 100.0
    vff: float = 0.5
    inertia_ratio: float = 1.0
    speed_loop_period_s: float = 1.0e-4
    accel_time_s: float = 0.2
    decel_time_s: float = 0.2
    s_curve_time_s: float = 0.05
    torque_limit_nm: float | None = None

    def __post_init__(self) -> None:
        check_range("rated_torque_nm", self.rated_torque_nm, 0.0, None, unit="N m", lo_open=True)
        check_range("peak_torque_nm", self.peak_torque_nm, self.rated_torque_nm, None, unit="N m")
        check_range("rated_speed_rpm", self.rated_speed_rpm, 0.0, None, unit="rpm", lo_open=True)
        check_range("max_speed_rpm", self.max_speed_rpm, self.rated_speed_rpm, None, unit="rpm")
        check_range("rotor_inertia_kg_m2", self.rotor_inertia_kg_m2, 0.0, None, unit="kg m2", lo_open=True)
        check_range("belt_ratio", self.belt_ratio, 0.0, None, lo_open=True)
        check_range("lead_m", self.lead_m, 0.0, 1.0, unit="m", lo_open=True)
        # upper bounds: ASD-A2 parameter ranges as recalled (P2-00, P2-04, P2-06), unconfirmed
        check_range("kpp_per_s", self.kpp_per_s, 0.0, 2047.0, unit="1/s")
        check_range("kvp_rad_per_s", self.kvp_rad_per_s, 0.0, 8191.0, unit="rad/s")
        check_range("kvi_rad_per_s", self.kvi_rad_per_s, 0.0, 1023.0, unit="rad/s")
        check_range("vff", self.vff, 0.0, 1.0)
        check_range("inertia_ratio", self.inertia_ratio, 0.0, 200.0)
        check_range("speed_loop_period_s", self.speed_loop_period_s, 0.0, 0.01, unit="s", lo_open=True)
        check_range("accel_time_s", self.accel_time_s, 0.0, 65.5, unit="s", lo_open=True)
        check_range("decel_time_s", self.decel_time_s, 0.0, 65.5, unit="s", lo_open=True)
        check_range("s_curve_time_s", self.s_curve_time_s, 0.0, 65.5, unit="s")
        if self.torque_limit_nm is not None:
            check_range("torque_limit_nm", self.torque_limit_nm, 0.0, self.peak_torque_nm,
                        unit="N m", lo_open=True)

    # --- drive train ------------------------------------------------------------------------
    @property
    def travel_per_motor_rev_m(self) -> float:
        """Carriage travel per motor revolution, m (lead / belt_ratio)."""
        return self.lead_m / self.belt_ratio

    @property
    def max_speed_m_per_s(self) -> float:
        """Carriage speed at the maximum motor speed, m/s (5000 rpm x 25 mm = 2.083 m/s)."""
        return self.max_speed_rpm / 60.0 * self.travel_per_motor_rev_m

    @property
    def rated_speed_m_per_s(self) -> float:
        """Carriage speed at the rated motor speed, m/s (1.25 m/s)."""
        return self.rated_speed_rpm / 60.0 * self.travel_per_motor_rev_m

    @property
    def force_per_torque_n_per_nm(self) -> float:
        """Ideal carriage force per motor torque, N/(N m) = 2 pi belt_ratio / lead (251.3 1/m)."""
        return TWO_PI / self.travel_per_motor_rev_m

    @property
    def torque_limit(self) -> float:
        """Effective torque limit, N m."""
        return self.peak_torque_nm if self.torque_limit_nm is None else self.torque_limit_nm

    def reflected_inertia_kg_m2(self, carriage_mass_kg: float) -> float:
        """Rotor plus carriage inertia at the motor shaft, kg m^2: J_m + m (travel/2 pi)^2."""
        r = self.travel_per_motor_rev_m / TWO_PI
        return self.rotor_inertia_kg_m2 + carriage_mass_kg * r * r

    # --- drive gains in SI ------------------------------------------------------------------
    @property
    def system_inertia_kg_m2(self) -> float:
        """Inertia the drive assumes, (1 + P1-37) J_motor, kg m^2."""
        return (1.0 + self.inertia_ratio) * self.rotor_inertia_kg_m2

    @property
    def speed_p_gain_nm_s_per_rad(self) -> float:
        """Speed-loop proportional gain, N m per rad/s: KVP * J_sys (``kvp`` of
        :func:`drive_torque_nm`)."""
        return self.kvp_rad_per_s * self.system_inertia_kg_m2

    @property
    def speed_i_gain_nm_per_rad(self) -> float:
        """Speed-loop integral gain, N m per rad of integrated speed error: KVI * KVP * J_sys
        (``kvi`` of :func:`drive_torque_nm`)."""
        return self.kvi_rad_per_s * self.kvp_rad_per_s * self.system_inertia_kg_m2

    def ramp_time_s(self, v_max_m_per_s: float, time_to_rated_s: float | None = None) -> float:
        """Convert a Delta acceleration time (0 to rated speed) to the ramp time 0 to ``v_max``.

        ``time_to_rated_s * v_max / v_rated`` (constant acceleration); default P1-34.
        :func:`plan_scurve` takes the latter.
        """
        t = self.accel_time_s if time_to_rated_s is None else time_to_rated_s
        return t * v_max_m_per_s / self.rated_speed_m_per_s


# --------------------------------------------------------------------------------------------
# Internal position command: trapezoid with S-curve smoothing
# --------------------------------------------------------------------------------------------
def _trap_pos_and_integral(t: np.ndarray, a1: float, a2: float, vp: float, t1: float, tc: float,
                           td: float, dist: float) -> tuple[np.ndarray, np.ndarray]:
    """Trapezoidal profile from rest at t=0: position p(t) and its time integral P(t)."""
    t2 = t1 + tc
    t3 = t2 + td
    p1 = 0.5 * a1 * t1 * t1
    p2 = p1 + vp * tc
    P1 = a1 * t1**3 / 6.0
    P2 = P1 + p1 * tc + 0.5 * vp * tc * tc
    P3 = P2 + p2 * td + 0.5 * vp * td * td - a2 * td**3 / 6.0
    p = np.zeros_like(t)
    P = np.zeros_like(t)
    m = (t > 0.0) & (t < t1)
    p[m] = 0.5 * a1 * t[m] ** 2
    P[m] = a1 * t[m] ** 3 / 6.0
    m = (t >= t1) & (t < t2)
    tau = t[m] - t1
    p[m] = p1 + vp * tau
    P[m] = P1 + p1 * tau + 0.5 * vp * tau * tau
    m = (t >= t2) & (t < t3)
    tau = t[m] - t2
    p[m] = p2 + vp * tau - 0.5 * a2 * tau * tau
    P[m] = P2 + p2 * tau + 0.5 * vp * tau * tau - a2 * tau**3 / 6.0
    m = t >= t3
    p[m] = dist
    P[m] = P3 + dist * (t[m] - t3)
    return p, P


@numba.njit(cache=True, nogil=True)
def _trap_pos_and_integral_into(p, P, t_s, shift_s, a1, a2, vp, t1, tc, td, dist):  # pragma: no cover - compiled
    """:func:`_trap_pos_and_integral` at ``t_s - shift_s``, compiled, into ``p`` and ``P``: the same
    expressions element by element (a long move's reference has 10^5 to 10^6 samples; the masked
    numpy form took 5 ms per 400 s move). ``tests/test_servo_drive.py`` holds it to the numpy form."""
    t2 = t1 + tc
    t3 = t2 + td
    p1 = 0.5 * a1 * t1 * t1
    p2 = p1 + vp * tc
    P1 = a1 * math.pow(t1, 3.0) / 6.0
    P2 = P1 + p1 * tc + 0.5 * vp * tc * tc
    P3 = P2 + p2 * td + 0.5 * vp * td * td - a2 * math.pow(td, 3.0) / 6.0
    ha1 = 0.5 * a1
    hvp = 0.5 * vp
    ha2 = 0.5 * a2
    for i in range(t_s.shape[0]):
        t = t_s[i] - shift_s
        if t >= t3:
            p[i] = dist
            P[i] = P3 + dist * (t - t3)
        elif t >= t2:
            tau = t - t2
            p[i] = p2 + vp * tau - ha2 * tau * tau
            P[i] = P2 + p2 * tau + hvp * tau * tau - a2 * math.pow(tau, 3.0) / 6.0
        elif t >= t1:
            tau = t - t1
            p[i] = p1 + vp * tau
            P[i] = P1 + p1 * tau + hvp * tau * tau
        elif t > 0.0:
            p[i] = ha1 * (t * t)
            P[i] = a1 * math.pow(t, 3.0) / 6.0
        else:
            p[i] = 0.0
            P[i] = 0.0


def plan_scurve(x0_m: float, x1_m: float, v_max_m_per_s: float, accel_time_s: float,
                s_curve_time_s: float, dt_s: float, *, decel_time_s: float | None = None,
                params: ServoParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Rest-to-rest reference move, ASD-A2 style, sampled every ``dt_s``.

    Construction: a trapezoidal speed profile whose ramps take ``accel_time_s`` (0 to
    ``v_max``; note Delta's P1-34 is 0 to rated speed, convert with
    :meth:`ServoParams.ramp_time_s`) and ``decel_time_s``, convolved with a unit-area box of
    width ``T_s = s_curve_time_s``. The convolution rounds each corner over ``T_s`` (T_s / 2
    either side), keeps the distance exactly, never raises the speed, and caps the
    acceleration at ``v_max / accel_time_s`` (equal to it when ``T_s <= accel_time_s``,
    ``v_max / T_s`` otherwise); the jerk is ``a / T_s``. The move lasts
    ``D / v_max + (t_acc + t_dec) / 2 + T_s``. A move shorter than ``v_max (t_acc + t_dec) / 2``
    is triangular: same acceleration, peak ``v_p = sqrt(2 D / (1/a1 + 1/a2))``.

    Parameters
    ----------
    x0_m, x1_m : float
        Start and end carriage positions, m.
    v_max_m_per_s : float
        Speed of the constant-speed segment, m/s; must not exceed the motor's maximum speed
        (``params.max_speed_m_per_s``, 2.083 m/s with the default :class:`ServoParams`).
    accel_time_s : float
        Ramp time 0 to ``v_max`` of the trapezoid, s (> 0).
    s_curve_time_s : float
        S-curve smoothing time, s (>= 0; 0 gives the plain trapezoid).
    dt_s : float
        Sample period, s.
    decel_time_s : float, optional
        Ramp time ``v_max`` to 0, s; default ``accel_time_s``.
    params : ServoParams, optional
        Source of the speed limit; default ``ServoParams()``.

    Returns
    -------
    x_ref_m : ndarray, shape (n,)
        Reference position at ``t = k dt_s``, k = 0 .. n-1, m; ``x_ref_m[0] = x0_m``,
        ``x_ref_m[-1] = x1_m`` exactly, n - 1 = ceil(duration / dt_s).
    v_ref_m_per_s : ndarray, shape (n,)
        Reference speed, m/s; 0 at both ends.

    Raises
    ------
    ParameterError
        ``v_max`` not in (0, max speed], non-positive times, ``dt_s <= 0``.
    """
    p = ServoParams() if params is None else params
    v = check_range("v_max_m_per_s", v_max_m_per_s, 0.0, p.max_speed_m_per_s, unit="m/s",
                    lo_open=True)
    ta = check_range("accel_time_s", accel_time_s, 0.0, None, unit="s", lo_open=True)
    td = ta if decel_time_s is None else check_range("decel_time_s", decel_time_s, 0.0, None,
                                                     unit="s", lo_open=True)
    ts = check_range("s_curve_time_s", s_curve_time_s, 0.0, None, unit="s")
    dt = check_range("dt_s", dt_s, 0.0, None, unit="s", lo_open=True)
    x0 = float(x0_m)
    x1 = float(x1_m)
    dist = abs(x1 - x0)
    sgn = 1.0 if x1 >= x0 else -1.0
    if dist == 0.0:
        return np.array([x0]), np.array([0.0])

    a1 = v / ta
    a2 = v / td
    if dist >= 0.5 * v * (ta + td):
        vp = v
    else:  # triangular: the ramps meet before v_max
        vp = math.sqrt(2.0 * dist / (1.0 / a1 + 1.0 / a2))
    t1 = vp / a1
    t_dec = vp / a2
    tc = (dist - 0.5 * vp * (t1 + t_dec)) / vp
    tc = max(tc, 0.0)
    duration = t1 + tc + t_dec + ts

    n_steps = math.ceil(duration / dt - 1e-9)
    t = np.arange(n_steps + 1, dtype=float) * dt
    pos, P = np.empty_like(t), np.empty_like(t)
    _trap_pos_and_integral_into(pos, P, t, 0.0, a1, a2, vp, t1, tc, t_dec, dist)
    if ts > 0.0:
        pos_b, P_b = np.empty_like(t), np.empty_like(t)
        _trap_pos_and_integral_into(pos_b, P_b, t, ts, a1, a2, vp, t1, tc, t_dec, dist)
        rel = (P - P_b) / ts
        vel = (pos - pos_b) / ts
    else:
        rel = pos
        vel = np.zeros_like(t)
        m = t < t1
        vel[m] = a1 * t[m]
        m = (t >= t1) & (t < t1 + tc)
        vel[m] = vp
        m = (t >= t1 + tc) & (t < t1 + tc + t_dec)
        vel[m] = vp - a2 * (t[m] - t1 - tc)
    np.clip(vel, 0.0, vp, out=vel)  # round-off only
    x = x0 + sgn * rel
    v_out = sgn * vel
    x[0] = x0
    v_out[0] = 0.0
    x[-1] = x1
    v_out[-1] = 0.0
    return x, v_out


# --------------------------------------------------------------------------------------------
# Cascaded position / speed loops
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def drive_torque_nm(state, x_m, v_m_per_s, x_ref_m, v_ref_m_per_s, dt_s, kpp_per_s, kvp, kvi,
                    vff, torque_limit_nm, lead_m, speed_limit_rad_per_s=1.0e300):
    """One speed-loop sample of the drive: torque command, N m.

    Maths (motor side, ``k = 2 pi / lead_m`` rad per m of carriage travel)::

        w_cmd = vff * k v_ref + kpp * k (x_ref - x)      clipped to +-speed_limit
        e     = w_cmd - k v                               speed error, rad/s
        I'    = I + kvi * e * dt                          integral term, N m
        if the output would saturate and e pushes further into saturation: I' = I
        I'    = clip(I', -T_lim, T_lim)
        T     = clip(kvp * e + I', -T_lim, T_lim)

    (conditional integration anti-windup: the integrator stops while the torque is at the
    limit in the direction of the error, and never exceeds the limit itself).

    Parameters
    ----------
    state : ndarray, shape (2,), float64
        ``[I, e]``: integral term, N m, and the last speed error, rad/s (diagnostic only).
        Mutated in place.
    x_m, v_m_per_s : float
        Measured carriage position, m, and speed, m/s.
    x_ref_m, v_ref_m_per_s : float
        Reference position, m, and speed, m/s (from :func:`plan_scurve`).
    dt_s : float
        Sample period, s; the torque is held for it.
    kpp_per_s : float
        Position loop gain, 1/s.
    kvp : float
        Speed-loop proportional gain, N m s/rad (:attr:`ServoParams.speed_p_gain_nm_s_per_rad`).
    kvi : float
        Speed-loop integral gain, N m/rad (:attr:`ServoParams.speed_i_gain_nm_per_rad`).
    vff : float
        Speed feed-forward fraction, 1.
    torque_limit_nm : float
        Torque limit, N m (> 0).
    lead_m : float
        Carriage travel per motor revolution, m (lead / belt ratio).
    speed_limit_rad_per_s : float, optional
        Clip of the speed command, rad/s (default: none).

    Returns
    -------
    float
        Motor torque command, N m.
    """
    k = 2.0 * np.pi / lead_m
    w_cmd = vff * k * v_ref_m_per_s + kpp_per_s * k * (x_ref_m - x_m)
    if w_cmd > speed_limit_rad_per_s:
        w_cmd = speed_limit_rad_per_s
    elif w_cmd < -speed_limit_rad_per_s:
        w_cmd = -speed_limit_rad_per_s
    e = w_cmd - k * v_m_per_s
    i_old = state[0]
    i_new = i_old + kvi * e * dt_s
    u = kvp * e + i_new
    if (u > torque_limit_nm and e > 0.0) or (u < -torque_limit_nm and e < 0.0):
        i_new = i_old
    if i_new > torque_limit_nm:
        i_new = torque_limit_nm
    elif i_new < -torque_limit_nm:
        i_new = -torque_limit_nm
    u = kvp * e + i_new
    if u > torque_limit_nm:
        u = torque_limit_nm
    elif u < -torque_limit_nm:
        u = -torque_limit_nm
    state[0] = i_new
    state[1] = e
    return u


def drive_torque_reference(state, x_m, v_m_per_s, x_ref_m, v_ref_m_per_s, dt_s, kpp_per_s, kvp,
                           kvi, vff, torque_limit_nm, lead_m, speed_limit_rad_per_s=1.0e300):
    """Plain-Python twin of :func:`drive_torque_nm` (same arguments, same maths), for tests."""
    k = TWO_PI / lead_m
    w_cmd = vff * k * v_ref_m_per_s + kpp_per_s * k * (x_ref_m - x_m)
    w_cmd = min(max(w_cmd, -speed_limit_rad_per_s), speed_limit_rad_per_s)
    e = w_cmd - k * v_m_per_s
    i_old = float(state[0])
    i_new = i_old + kvi * e * dt_s
    u = kvp * e + i_new
    if (u > torque_limit_nm and e > 0.0) or (u < -torque_limit_nm and e < 0.0):
        i_new = i_old
    i_new = min(max(i_new, -torque_limit_nm), torque_limit_nm)
    u = min(max(kvp * e + i_new, -torque_limit_nm), torque_limit_nm)
    state[0] = i_new
    state[1] = e
    return u
