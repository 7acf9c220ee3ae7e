"""Tests of lft_twin.plant.servo_drive: S-curve reference, cascaded drive loops."""
from __future__ import annotations

import math

import numpy as np
import pytest

from lft_twin.errors import ParameterError
from lft_twin.plant.servo_drive import (
    ServoParams,
    drive_torque_nm,
    drive_torque_reference,
    plan_scurve,
)


# ---------------------------------------------------------------------------------- params
def test_derived_properties():
    p = ServoParams()
    assert p.max_speed_m_per_s == pytest.approx(5000 / 60 * 0.025)  # 2.0833 m/s by hand
    assert p.max_speed_m_per_s == pytest.approx(2.0833333, rel=1e-7)
    assert p.force_per_torque_n_per_nm == pytest.approx(2 * math.pi / 0.025)  # 251.33 N per N m
    assert p.torque_limit == 19.1
    # 2 kW at 3000 rpm -> 6.366 N m, the rated torque to 0.1 %
    assert 2000.0 / (3000 * 2 * math.pi / 60) == pytest.approx(p.rated_torque_nm, rel=1e-3)
    # Delta P1-34 is 0 -> 3000 rpm (1.25 m/s); the same slope to 0.1 m/s takes 0.1/1.25 of it
    assert p.ramp_time_s(0.1, 0.2) == pytest.approx(0.2 * 0.1 / 1.25)


def test_params_range_checked():
    with pytest.raises(ParameterError, match="lead_m"):
        ServoParams(lead_m=-0.01)
    with pytest.raises(ParameterError, match="torque_limit_nm"):
        ServoParams(torque_limit_nm=25.0)


# ---------------------------------------------------------------------------------- S-curve
def test_scurve_trapezoid_exact_end_speed_accel_and_duration():
    # D = 1 m, v = 0.5 m/s, t_acc = t_dec = 0.2 s (a = 2.5 m/s^2), T_s = 0.05 s, dt = 1 ms.
    # Closed form, by hand: the trapezoid covers D with ramps of 0.2 s each, so it lasts
    #   T0 = t_acc + (D - v t_acc) / v + t_dec = D/v + (t_acc + t_dec)/2 = 2 + 0.2 = 2.2 s;
    # the S-curve is a convolution with a unit box of width T_s: it adds T_s -> T = 2.25 s.
    # Samples at k dt, k = 0 .. ceil(T/dt) = 2250 -> 2251 samples.
    d, v, ta, ts, dt = 1.0, 0.5, 0.2, 0.05, 1e-3
    x, vel = plan_scurve(0.0, d, v, ta, ts, dt)
    t_closed = d / v + ta + ts
    assert len(x) == len(vel) == round(t_closed / dt) + 1 == 2251
    assert x[0] == 0.0 and vel[0] == 0.0
    assert x[-1] == d and vel[-1] == 0.0  # exactly
    assert vel.max() <= v  # never above v_max (the box average of a speed <= v)
    assert vel.max() == pytest.approx(v, rel=1e-12)  # and reaches it on the cruise
    acc = np.diff(vel) / dt
    a_closed = v / ta  # 2.5 m/s^2
    assert np.abs(acc).max() <= a_closed * (1 + 1e-9)
    assert np.abs(acc).max() == pytest.approx(a_closed, rel=1e-6)  # attained (T_s < t_acc)
    # the ramp is not steeper than the jerk limit a / T_s (S-curve): accel changes by at most
    # a dt / T_s per sample
    assert np.abs(np.diff(acc)).max() <= a_closed * dt / ts * (1 + 1e-6)
    # velocity and position consistent: trapezoidal-rule integral of v is x to O(dt^2 jerk)
    xi = np.concatenate([[0.0], np.cumsum(0.5 * (vel[1:] + vel[:-1]) * dt)])
    assert np.abs(xi - x).max() < 1e-6
    assert np.all(np.diff(x) >= 0.0)


def test_scurve_without_smoothing_is_the_trapezoid():
    x, vel = plan_scurve(0.2, 1.2, 0.5, 0.2, 0.0, 1e-3)
    assert len(x) == round((1.0 / 0.5 + 0.2) / 1e-3) + 1
    # at t = 0.1 s (mid ramp) the trapezoid has v = a t = 0.25 m/s, x = x0 + a t^2/2
    assert vel[100] == pytest.approx(0.25, rel=1e-12)
    assert x[100] == pytest.approx(0.2 + 0.5 * 2.5 * 0.1**2, rel=1e-12)


def test_scurve_triangular_short_move():
    # D = 10 mm < v t_acc = 0.1 m: the ramps meet below v_max. a = 2.5 m/s^2, by hand:
    #   v_p = sqrt(a D) = 0.1581 m/s, t_ramp = sqrt(D/a) = 0.06325 s, T = 2 t_ramp + T_s.
    d, v, ta, dt = 0.01, 0.5, 0.2, 1e-4
    a = v / ta
    x, vel = plan_scurve(0.0, d, v, ta, 0.0, dt)
    assert vel.max() == pytest.approx(math.sqrt(a * d), rel=1e-3)  # sampled peak: dt a / v_p
    assert len(x) - 1 == math.ceil(2 * math.sqrt(d / a) / dt - 1e-9)
    assert x[-1] == d and vel[-1] == 0.0
    ts = 0.05
    x, vel = plan_scurve(0.0, d, v, ta, ts, dt)
    assert len(x) - 1 == math.ceil((2 * math.sqrt(d / a) + ts) / dt - 1e-9)
    assert x[-1] == d and vel.max() < math.sqrt(a * d)  # smoothing lowers a triangle's peak
    assert np.abs(np.diff(vel) / dt).max() <= a * (1 + 1e-9)


def test_scurve_backwards_and_zero_move():
    x, vel = plan_scurve(1.0, 0.0, 1.0, 0.3, 0.1, 1e-3)
    xf, vf = plan_scurve(0.0, 1.0, 1.0, 0.3, 0.1, 1e-3)
    np.testing.assert_allclose(x, 1.0 - xf, atol=1e-15)
    np.testing.assert_allclose(vel, -vf, atol=1e-15)
    x, vel = plan_scurve(0.5, 0.5, 1.0, 0.3, 0.1, 1e-3)
    assert x.tolist() == [0.5] and vel.tolist() == [0.0]


def test_scurve_refuses_too_fast():
    limit = ServoParams().max_speed_m_per_s
    with pytest.raises(ParameterError) as ei:
        plan_scurve(0.0, 1.0, 2.5, 0.2, 0.05, 1e-3)
    msg = str(ei.value)
    assert "v_max_m_per_s" in msg and "2.5" in msg and f"{limit:g}" in msg  # 2.08333
    plan_scurve(0.0, 1.0, limit, 0.2, 0.05, 1e-3)  # the limit itself is allowed
    with pytest.raises(ParameterError, match="accel_time_s"):
        plan_scurve(0.0, 1.0, 0.5, 0.0, 0.05, 1e-3)


# ---------------------------------------------------------------------------------- loops
CARRIAGE_KG = 20.0  # test load; any positive mass works


def _rig(kvi_scale: float = 1.0):
    """Drive parameters with P1-37 matching the test load, and the true load inertia."""
    base = ServoParams()
    j = base.reflected_inertia_kg_m2(CARRIAGE_KG)  # J_m + m (lead / 2 pi)^2 = 7.67e-4 kg m^2
    p = ServoParams(inertia_ratio=j / base.rotor_inertia_kg_m2 - 1.0)
    return p, j, kvi_scale * p.speed_i_gain_nm_per_rad


def _simulate(p, j, kvi, x_ref, v_ref, drag_n=0.0, fn=drive_torque_nm):
    """Rigid load at the motor shaft, semi-implicit Euler at the speed-loop period; the drive
    samples position/speed and holds its torque for one period. ``drag_n``: constant force
    on the carriage toward -x (stands for the friction load of a forward run)."""
    dt = p.speed_loop_period_s
    k = p.force_per_torque_n_per_nm  # rad of motor per m of carriage
    t_drag = drag_n / k  # N m at the motor
    state = np.zeros(2)
    th = w = 0.0
    n = len(x_ref)
    out = {key: np.empty(n) for key in ("x", "v", "tq", "i", "e")}
    for i in range(n):
        x, v = th / k, w / k
        tq = fn(state, x, v, x_ref[i], v_ref[i], dt, p.kpp_per_s, p.speed_p_gain_nm_s_per_rad,
                kvi, p.vff, p.torque_limit, p.travel_per_motor_rev_m)
        out["x"][i], out["v"][i], out["tq"][i] = x, v, tq
        out["i"][i], out["e"][i] = state[0], state[1]
        w += (tq - t_drag) / j * dt
        th += w * dt
    return out


def test_constant_speed_tracking_integrator_removes_speed_error():
    p, j, kvi = _rig()
    dt = p.speed_loop_period_s
    v = 0.1
    x_ref, v_ref = plan_scurve(0.0, 0.3, v, 0.1, 0.02, dt)  # cruise from 0.11 s to 3.0 s
    hold = int(0.3 / dt)  # then hold the end point 0.3 s (10 / KPP) to let the lag settle
    x_ref = np.concatenate([x_ref, np.full(hold, x_ref[-1])])
    v_ref = np.concatenate([v_ref, np.zeros(hold)])
    drag = 100.0  # N, of the order of the sample friction
    k = p.force_per_torque_n_per_nm
    i_end = int(2.5 / dt)  # 2.4 s of cruise: >> 1/KPP = 29 ms, the slowest closed-loop pole
    r = _simulate(p, j, kvi, x_ref, v_ref, drag)
    # With the integrator the speed-loop error goes to 0 and the torque carries the drag:
    assert abs(r["e"][i_end]) < 1e-6  # rad/s (vs 1.04 rad/s without I, below)
    assert r["tq"][i_end] == pytest.approx(drag / k, rel=1e-6)
    assert r["v"][i_end] == pytest.approx(v, rel=1e-9)
    # Closed-form steady position lag, type-1 position loop with feed-forward:
    #   w_cmd = vff w_ref + KPP e_theta = w_ref  ->  e_x = (1 - vff) v / KPP   (1.43 mm)
    lag = (1.0 - p.vff) * v / p.kpp_per_s
    assert x_ref[i_end] - r["x"][i_end] == pytest.approx(lag, rel=1e-6)
    # Without the integrator the speed loop needs an error e = T_drag / Kv to carry the drag,
    # and the position lag grows by e / (KPP k): an independent check of the loop structure.
    r0 = _simulate(p, j, 0.0, x_ref, v_ref, drag)
    e_p = drag / k / p.speed_p_gain_nm_s_per_rad
    assert r0["e"][i_end] == pytest.approx(e_p, rel=1e-6)
    assert x_ref[i_end] - r0["x"][i_end] == pytest.approx(lag + e_p / (p.kpp_per_s * k), rel=1e-6)
    # the move ends on target: after 10 position-loop time constants the residual is
    # e^-10 of the 1.4 mm lag, ~0.1 um; the integrator carries the constant drag at rest
    assert r["x"][-1] == pytest.approx(0.3, abs=1e-6)


def _naive_pi(state, x, v, x_ref, v_ref, dt, kpp, kvp, kvi, vff, tlim, lead):
    """The same loops with an unconditioned integrator (windup), for comparison only."""
    k = 2 * math.pi / lead
    e = vff * k * v_ref + kpp * k * (x_ref - x) - k * v
    state[0] += kvi * e * dt
    state[1] = e
    return min(max(kvp * e + state[0], -tlim), tlim)


def test_big_step_saturates_without_windup():
    p, j, kvi = _rig()
    dt = p.speed_loop_period_s
    step = 0.05  # m: speed command KPP k step = 440 rad/s, torque demand Kv e = 169 N m >> 19.1
    n = int(0.6 / dt)
    x_ref, v_ref = np.full(n, step), np.zeros(n)
    r = _simulate(p, j, kvi, x_ref, v_ref)
    assert r["tq"].max() == p.torque_limit  # saturates at the limit, exactly
    assert np.abs(r["tq"]).max() <= p.torque_limit
    assert (r["tq"] == p.torque_limit).sum() > 50  # for several ms, not a blip
    assert np.abs(r["i"]).max() <= p.torque_limit  # integrator bounded by the limit
    overshoot = r["x"].max() - step
    assert overshoot < 0.01 * step  # measured ~0: conditional integration
    assert r["x"][-1] == pytest.approx(step, abs=1e-6)
    # The same loops with a plain integrator wind up during the 13 ms at the limit: the
    # integral term grows far past the torque limit (measured 128 N m vs 5.5 N m here) and
    # the speed overshoots its command (speed error down to -259 rad/s vs -21 rad/s).
    rn = _simulate(p, j, kvi, x_ref, v_ref, fn=_naive_pi)
    assert np.abs(rn["i"]).max() > 5 * p.torque_limit
    assert r["e"].min() > 0.2 * rn["e"].min()
    assert r["v"].max() < 0.8 * rn["v"].max()


def test_njit_equals_reference():
    rng = np.random.default_rng(5)
    p, _, kvi = _rig()
    s1 = np.zeros(2)
    s2 = np.zeros(2)
    for _ in range(5000):
        x = rng.normal(0, 0.01)
        v = rng.normal(0, 0.5)
        xr = x + rng.normal(0, 0.005)
        vr = rng.normal(0, 0.5)
        tlim = rng.uniform(0.5, 19.1)  # many samples saturate
        args = (x, v, xr, vr, 1e-4, p.kpp_per_s, p.speed_p_gain_nm_s_per_rad, kvi, p.vff, tlim, 0.025)
        a = drive_torque_nm(s1, *args)
        b = drive_torque_reference(s2, *args)
        assert a == pytest.approx(b, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(s1, s2, rtol=1e-12, atol=1e-12)
    # optional speed clip
    a = drive_torque_nm(np.zeros(2), 0.0, 0.0, 1.0, 0.0, 1e-4, 35.0, 0.4, 40.0, 0.5, 1e9, 0.025, 100.0)
    b = drive_torque_reference(np.zeros(2), 0.0, 0.0, 1.0, 0.0, 1e-4, 35.0, 0.4, 40.0, 0.5, 1e9, 0.025, 100.0)
    assert a == pytest.approx(b, rel=1e-12) and a == pytest.approx(0.4 * 100.0 + 40.0 * 100.0 * 1e-4, rel=1e-12)


def test_compiled_trapezoid_equals_numpy_form():
    """The compiled profile (plan_scurve's hot loop) against the masked numpy form it replaced:
    the same expressions, equal to round-off (pow from libm against numpy's power)."""
    from lft_twin.plant.servo_drive import _trap_pos_and_integral, _trap_pos_and_integral_into

    for a1, a2, vp, t1, tc, td, dist in ((0.05, 0.05, 0.005, 0.1, 399.9, 0.1, 2.0),  # 400 s slide at 5 mm/s
                                         (2.0, 2.0, 0.3, 0.15, 0.0, 0.15, 0.045),  # triangular
                                         (1.0, 0.5, 0.1, 0.1, 5.0, 0.2, 0.515)):
        t = np.arange(int((t1 + tc + td + 0.2) / 5e-4) + 1) * 5e-4
        for shift in (0.0, 0.05):
            p_ref, P_ref = _trap_pos_and_integral(t - shift, a1, a2, vp, t1, tc, td, dist)
            p, P = np.empty_like(t), np.empty_like(t)
            _trap_pos_and_integral_into(p, P, t, shift, a1, a2, vp, t1, tc, td, dist)
            np.testing.assert_allclose(p, p_ref, rtol=1e-14, atol=1e-15)
            np.testing.assert_allclose(P, P_ref, rtol=1e-13, atol=1e-15)
