"""The compiled loop (lft_twin.compiled_loop) against the readable one.

Each mirror is held to its readable reference with ``==`` (the same IEEE operations in the same
order; numba without fastmath and CPython call the same libm), and whole runs of the quickstart
rig, at full dynamics and fast-forward, give the same log, poses and run figures bit for bit.
"""
from __future__ import annotations

import copy
import dataclasses
import tomllib

import numpy as np
import pytest

from lft_twin.compiled_loop import mirrors as M
from lft_twin.controllers.labview_pid import LabviewPid, PidGains, PidParams
from lft_twin.laws.fast import abrasive_pressure_into, semi_empirical_rate_into, wear_apply
from lft_twin.laws.wear import make_wear_law
from lft_twin.material import load_material
from lft_twin.plant.pneumatics import PneumaticChain
from lft_twin.plant.sensors import FRICTION_CELL, NORMAL_CELL, LoadCell, quantise_adc, quantise_dac
from lft_twin.plant.thermal import SampleThermal, ThermalParams
from lft_twin.scenario import ScenarioError, load_scenario, scenario_from_dict
from lft_twin.sim import Simulation


# ------------------------------------------------------------------------------------- mirrors
@pytest.mark.parametrize("params", [
    PidParams(gains=PidGains(0.01, 0.0015, 0.0)),
    PidParams(gains=PidGains(0.02, 0.002, 0.0004), beta=0.7, gamma=0.3, linearity=0.4, alpha=0.2),
    PidParams(gains=PidGains(0.05, 0.0, 0.001), output_low_v=-1.0, output_high_v=2.0),
])
def test_pid_mirror_equals_labview_pid(params):
    """Random setpoints, loads and loop periods, manual and automatic, into saturation both ways."""
    rng = np.random.default_rng(4)
    ref = LabviewPid(params)
    s = np.zeros(M.PID_STATE_SIZE)
    for i in range(3000):
        if i % 500 == 0:  # mode changes happen in Python (Main.vi), between loops
            ref.set_manual(float(rng.uniform(0, 5))) if i % 1000 == 0 else ref.set_auto()
            M.pid_state_into(s, ref)
        sp = float(rng.choice([0.0, 129.03, rng.uniform(0, 490)]))
        pv = float(sp + rng.normal(0, 30))
        dt = float(rng.choice([0.002, rng.uniform(0.001, 0.003)]))
        u_ref = ref.update(sp, pv, dt)
        u = M.pid_update(s, M.pid_params(ref), sp, pv, dt)
        assert u == u_ref
        back = LabviewPid(params)
        back.state = copy.deepcopy(ref.state)
        M.pid_state_from(s, back)
        assert back.state == ref.state


def test_pneumatic_mirror_equals_chain():
    """Filling, venting through the exhaust, the deadband, saturation and a moving piston."""
    rng = np.random.default_rng(5)
    chain = PneumaticChain()
    period = 0.002
    c = M.pneumatic_params(chain, period)
    st = np.zeros(M.PNEU_STATE_SIZE)
    M.pneumatic_state_into(st, chain)
    cmd = 0.0
    for i in range(4000):
        if i % 200 == 0:
            cmd = float(rng.choice([0.0, 10.5, rng.uniform(0, 10)]))
        cmd_i = cmd + float(rng.normal(0, 0.005))  # inside and outside the deadband
        x = float(rng.uniform(-0.01, 0.06))  # clamped to the stroke both ways
        v = float(rng.normal(0, 0.02)) if i % 3 else 0.0
        chain.step(period, cmd_i, x, v)
        assert M.pneumatic_step(st, c, period, cmd_i, x, v)
        ref = np.zeros(M.PNEU_STATE_SIZE)
        M.pneumatic_state_into(ref, chain)
        assert np.array_equal(st, ref), i
        assert M.pneumatic_force(st, c) == chain.force_n
    assert not M.pneumatic_step(st, c, period, 2.0e6, 0.01, 0.0)  # refused like the readable step's check


def test_load_cell_and_converter_mirrors():
    rng = np.random.default_rng(6)
    for params in (NORMAL_CELL, FRICTION_CELL):
        cell = LoadCell(params, np.random.default_rng(7))
        c = M.load_cell_params(cell)
        for f in np.concatenate([rng.uniform(-900, 900, 2000), [0.0, params.capacity_n, -params.capacity_n]]):
            f = float(f)
            z = float(cell.state.values[cell.state.index]) if cell.state.index < cell.state.values.shape[0] else None
            y = cell.measure(f)
            z = float(cell.state.values[cell.state.index - 1]) if z is None else z
            assert M.load_cell_measure(c, f, z) == y
    for v in np.concatenate([rng.uniform(-12, 12, 5000), np.arange(-5, 5) * 20.0 / 65536 * 0.5]):
        v = float(v)  # the half-LSB points check round-half-to-even
        assert M.quantise_adc(v, 10.0) == quantise_adc(v, 10.0)
        assert M.quantise_dac(v, -10.0, 10.0) == quantise_dac(v)


def test_thermal_mirror_equals_step():
    mat = load_material("compound_A")
    model = SampleThermal(ThermalParams(), area_m2=0.0254 ** 2, thickness_m=0.0127, density_kg_m3=mat.density_kg_m3,
                          specific_heat_j_per_kg_k=mat.specific_heat_j_per_kg_k, ambient_c=23.0, dt_s=0.01)
    c = M.thermal_params(model)
    temps = np.array([model.state.layer_c, model.state.bulk_c])
    for q in np.random.default_rng(8).uniform(-5, 60, 2000):
        model.step(float(q))
        M.thermal_step(temps, c, float(q))
        assert temps[0] == model.state.layer_c and temps[1] == model.state.bulk_c


def test_wear_fast_path_equals_semi_empirical_law():
    """The compiled semi-empirical law against the readable one (numpy's power may differ from
    libm's pow in the last ulp: 1e-13 relative), and the abrasive mask and bed update against
    their closed forms."""
    mat = load_material("compound_A")
    law = make_wear_law("semi_empirical", mat.wear_semi_empirical)
    rng = np.random.default_rng(9)
    n = 256
    p = rng.uniform(0, 6e5, n)
    p[:20] = 0.0
    v = rng.uniform(0, 0.2, n)
    v[20:30] = 0.0
    area = np.full(n, 0.0254 ** 2 / n)
    ref = law.mass_rate_mg_per_s(p, v, area, float(area.sum()))
    out = np.empty(n)
    from lft_twin.components import semi_empirical_args
    semi_empirical_rate_into(out, p, v, area, float(area.sum()), *semi_empirical_args(law))
    np.testing.assert_allclose(out, ref, rtol=1e-13, atol=0.0)
    assert np.all(out[:30] == 0.0)
    # abrasive mask: nodes at x in [-0.0127, 0.0127] with the body at 0.5 m, region [0.495, 0.51]
    local_x = np.linspace(-0.0127, 0.0127, n)
    regions = np.array([[0.495, 0.51], [2.0, 3.0]])
    pressed_p = np.empty(n)
    any_p = abrasive_pressure_into(pressed_p, p, local_x, 0.5, regions)
    x = 0.5 + local_x
    assert np.array_equal(pressed_p, np.where((x >= 0.495) & (x <= 0.51), p, 0.0)) and any_p
    # bed: k_i = k0_i t / (t - w_i), c_i = c0_i sqrt(sum k / sum k0), bound = strain * thinnest
    t, rho = 0.0127, mat.density_kg_m3
    k0, c0 = np.full(n, 1.5e3), np.full(n, 2.0)
    depth, k, cc, prm = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(4)
    dm = rng.uniform(0, 0.05, n)
    loss, thinnest, omega = wear_apply(dm, depth, rho, area, t, 5e-4, k0, c0, float(k0.sum()), k, cc, prm, 1,
                                       0.3, 0.8)
    w = dm * 1e-6 / (rho * area)
    np.testing.assert_allclose(depth, w, rtol=1e-15)
    np.testing.assert_allclose(k, k0 * t / (t - w), rtol=1e-14)
    np.testing.assert_allclose(cc, c0 * np.sqrt(k.sum() / k0.sum()), rtol=1e-14)
    assert prm[1] == pytest.approx(0.3 * (t - w.max()), rel=1e-14)
    assert loss == pytest.approx(dm.sum(), rel=1e-13) and thinnest == pytest.approx(t - w.max(), rel=1e-14)
    assert omega == pytest.approx(np.sqrt(k.sum() / 0.8), rel=1e-14)


# ------------------------------------------------------------------------------------ whole runs
def _scenario(loop: str, fidelity: str, **test):
    sc = load_scenario("quickstart")
    with open(sc.source, "rb") as f:
        d = tomllib.load(f)
    d["scene"].update(loop=loop, fidelity=fidelity)
    d["contact"].update(nx=8, ny=8)
    d["test"].update(n_runin_runs=0, n_measured_runs=1, **test)
    return scenario_from_dict(d, source=sc.source)


@pytest.mark.parametrize("fidelity", ["full", "fast_forward"])
def test_compiled_loop_reproduces_readable_loop(fidelity):
    """One whole run of the rig (homing, loading, the slide, the scale, the return): the same
    numbers bit for bit, and most of the integrated steps ran compiled."""
    runs = {}
    for loop in ("readable", "compiled"):
        sim = Simulation(_scenario(loop, fidelity))
        runs[loop] = (sim.run(), sim)
    a, b = runs["readable"][0], runs["compiled"][0]
    assert a.compiled_steps == 0
    integrated = b.steps - b.jumped_steps
    assert b.compiled_steps > 0.8 * integrated, (b.compiled_steps, integrated)
    assert (a.steps, a.jumped_steps, a.n_jumps, a.stop_reason) == (b.steps, b.jumped_steps, b.n_jumps, b.stop_reason)
    assert np.array_equal(a.series.t_s, b.series.t_s)
    for name, col in a.series.signals.items():
        assert np.array_equal(col, b.series.signals[name], equal_nan=True), name
    assert np.array_equal(a.poses.t_s, b.poses.t_s)
    for name, q in a.poses.bodies.items():
        assert np.array_equal(q, b.poses.bodies[name]), name
    assert np.array_equal(a.patch.pressure_pa, b.patch.pressure_pa)
    assert np.array_equal(a.patch.wear_depth_m, b.patch.wear_depth_m)
    for ra, rb in zip(a.runs, b.runs, strict=True):
        fa = {k: v for k, v in dataclasses.asdict(ra).items() if k != "wall_time_s"}
        fb = {k: v for k, v in dataclasses.asdict(rb).items() if k != "wall_time_s"}
        assert fa == fb
    sa, sb = runs["readable"][1], runs["compiled"][1]
    assert sa.pneumatic.state == sb.pneumatic.state
    assert sa.controller.pid.state == sb.controller.pid.state
    assert sa.wear.state == sb.wear.state
    assert np.array_equal(sa.data.qpos, sb.data.qpos)


def test_readable_loop_is_chosen_where_no_mirror_exists():
    sim = Simulation(_scenario("compiled", "full"))
    assert sim.compiled_loop.unsupported is None
    assert Simulation(_scenario("readable", "full")).compiled_loop is None
    sc = load_scenario("pneumatic_only")
    assert Simulation(sc).compiled_loop.unsupported == "the controller program is not the test sequence"


def test_loop_key_is_checked():
    with pytest.raises(ScenarioError, match=r"\[scene\].*loop.*'compiled' or 'readable'"):
        _scenario("fast", "full")


def test_compiled_loop_stops_with_the_readable_loops_error():
    """A sample worn through in the middle of a compiled segment: the same error, at the same time."""
    from lft_twin.stability import DivergenceError

    msgs = {}
    for loop in ("readable", "compiled"):
        sc = load_scenario("quickstart")
        with open(sc.source, "rb") as f:
            d = tomllib.load(f)
        d["scene"]["loop"] = loop
        d["contact"].update(nx=8, ny=8, wear_params={**d["contact"].get("wear_params", {}), "K_over_H": 1000.0})
        d["sample"]["thickness_mm"] = 2.0
        d["test"].update(n_runin_runs=0, n_measured_runs=1)
        sim = Simulation(scenario_from_dict(d, source=sc.source))
        with pytest.raises(DivergenceError, match="worn through") as err:
            sim.run()
        msgs[loop] = str(err.value)
    assert msgs["compiled"] == msgs["readable"]
