"""Campaign files, designs, plan, registry, runner, results table and CLI (issue 8)."""
from __future__ import annotations

import csv
import itertools
import math
import sqlite3

import numpy as np
import pytest

from lft_twin.campaign.metrics import scale_loss_per_run_mg, scale_slope_se_mg
from lft_twin.campaign.registry import Registry
from lft_twin.campaign.results import COLUMNS, read_results
from lft_twin.campaign.runner import run_campaign
from lft_twin.campaign.spec import CampaignError, apply_override, campaign_from_dict, load_campaign
from lft_twin.cli import main

#: Tiny runs for the tests: one measured run, no run-in, 4 x 4 nodes, 100 mm/s (about 1.3 s each).
TINY = {"test": {"n_runin_runs": 0, "n_measured_runs": 1}, "contact": {"nx": 4, "ny": 4}}

def _campaign(factors, design=None, **camp):
    d = {"campaign": {"name": "t", "base": "quickstart", "seed": 3} | camp, "overrides": TINY, "factors": factors}
    if design is not None:
        d["design"] = design
    return campaign_from_dict(d)

# ------------------------------------------------------------------------------ overrides and spec
def test_override_replaces_other_spellings_and_the_load_pressure_pair():
    d = {"test": {"sliding_speed_m_per_s": 0.1, "normal_load_n": 100.0}}
    apply_override(d, "test.sliding_speed_mm_per_s", 20.0)
    apply_override(d, "test.nominal_pressure_mpa", 0.3)
    apply_override(d, "parts.drive.screw", "compliant")
    assert d == {"test": {"sliding_speed_mm_per_s": 20.0, "nominal_pressure_mpa": 0.3},
                 "parts": {"drive": {"screw": "compliant"}}}
    with pytest.raises(CampaignError, match="not a table"):
        apply_override({"test": 3}, "test.ambient_temp_c", 1.0)

def test_spec_errors_are_one_line_and_name_the_key():
    cases = [
        ({"campaign": {"base": "quickstart", "sedd": 1}, "factors": [{"name": "a", "key": "test.ambient_temp_c", "levels": [1]}]},
         "[campaign] sedd"),
        ({"campaign": {"base": "nope"}, "factors": [{"name": "a", "key": "test.ambient_temp_c", "levels": [1]}]},
         "unknown packaged scenario"),
        ({"campaign": {"base": "quickstart"}, "factors": [{"name": "a", "key": "test.temperature", "levels": [1]}]},
         "unknown key"),
        ({"campaign": {"base": "quickstart"}, "design": {"kind": "fractional", "generator": "a"},
          "factors": [{"name": "a", "key": "test.ambient_temp_c", "levels": [1, 2, 3]}]}, "exactly 2 levels"),
        ({"campaign": {"base": "quickstart"}, "design": {"kind": "sobol", "samples": 6},
          "factors": [{"name": "a", "key": "test.ambient_temp_c", "bounds": [0, 1]}]}, "power of two"),
        ({"campaign": {"base": "quickstart"}, "design": {"kind": "morris", "trajectories": 4},
          "factors": [{"name": "a", "key": "test.ambient_temp_c", "levels": [1, 2]}]}, "bounds"),
        ({"campaign": {"base": "quickstart", "outputs": ["cof"]},
          "factors": [{"name": "a", "key": "test.ambient_temp_c", "levels": [1]}]}, "unknown output"),
    ]
    for d, text in cases:
        with pytest.raises(CampaignError) as ei:
            campaign_from_dict(d, source="c.toml")
        msg = str(ei.value)
        assert text in msg and "\n" not in msg and msg.startswith("c.toml")

def test_table_3_3_campaign_is_the_full_factorial_of_the_dissertation():
    spec = load_campaign("doe_table_3_3")
    pts = spec.points()
    # Table 3-3: 2 compounds x 6 pressures x 5 velocities, each combination exactly once
    want = set(itertools.product(["compound_A", "compound_B"], [0.1, 0.15, 0.2, 0.25, 0.3, 0.4], [5.0, 10.0, 20.0, 50.0, 100.0]))
    got = [(p["compound"], p["pressure_mpa"], p["speed_mm_per_s"]) for p in pts]
    assert len(got) == 60 and set(got) == want
    sc = spec.scenario(spec.plan()[0])
    assert (sc.test.n_runin_runs, sc.test.n_measured_runs) == (5, 6)

def test_fractional_lhs_sobol_and_morris_designs():
    two = [{"name": n, "key": k, "levels": lv} for n, k, lv in (
        ("a", "test.ambient_temp_c", [10.0, 30.0]), ("b", "test.sliding_speed_mm_per_s", [50.0, 100.0]),
        ("c", "sample.compound", ["compound_A", "compound_B"]))]
    frac = _campaign(two, {"kind": "fractional", "generator": "a b ab"})
    pts = frac.points()
    # 2^(3-1): 4 runs, and c is the product (alias) of a and b: + where a and b are at the same level
    assert len(pts) == 4
    for p in pts:
        same = (p["a"] == 30.0) == (p["b"] == 100.0)
        assert (p["c"] == "compound_B") == same
    lhs = _campaign([{"name": "a", "key": "test.ambient_temp_c", "bounds": [0.0, 50.0]},
                     {"name": "b", "key": "test.nominal_pressure_mpa", "bounds": [0.1, 0.4]}],
                    {"kind": "lhs", "samples": 10})
    x = np.array([[p["a"], p["b"]] for p in lhs.points()])
    # Latin hypercube: every one of the 10 strata of each factor holds exactly one sample
    for j, (lo, hi) in enumerate(((0.0, 50.0), (0.1, 0.4))):
        strata = np.floor((x[:, j] - lo) / (hi - lo) * 10).astype(int)
        assert sorted(strata) == list(range(10))
    bounded = [{"name": "a", "key": "test.ambient_temp_c", "bounds": [0.0, 50.0]},
               {"name": "b", "key": "test.nominal_pressure_mpa", "bounds": [0.1, 0.4]},
               {"name": "c", "key": "test.sliding_speed_mm_per_s", "bounds": [20.0, 100.0]}]
    assert len(_campaign(bounded, {"kind": "sobol", "samples": 8}).points()) == 8 * (3 + 2)  # Saltelli N (D + 2)
    assert len(_campaign(bounded, {"kind": "morris", "trajectories": 3}).points()) == 3 * (3 + 1)  # r (D + 1)

def test_plan_is_reproducible_randomised_and_seeds_differ():
    f = [{"name": "p", "key": "test.nominal_pressure_mpa", "levels": [0.1, 0.2, 0.3, 0.4]}]
    a = _campaign(f, replicates=3).plan()
    b = _campaign(f, replicates=3).plan()
    assert a == b
    assert sorted(r.order_index for r in a) == list(range(12))
    assert [r.order_index for r in a] != list(range(12))
    assert len({r.seed for r in a}) == 12
    assert [r.order_index for r in _campaign(f, replicates=3, randomise=False).plan()] == list(range(12))

# ------------------------------------------------------------------------------ registry
def test_registry_records_once_and_refuses_another_campaign(tmp_path):
    spec = _campaign([{"name": "p", "key": "test.nominal_pressure_mpa", "levels": [0.1, 0.2]}])
    with Registry(tmp_path / "r.sqlite") as reg:
        reg.init_plan("t", spec.fingerprint(), spec.plan())
        o = {"run_id": spec.plan()[0].run_id, "status": "failed", "diagnosis": "x", "metrics": {}}
        assert reg.record(o) is True
        assert reg.record(o) is False
        assert reg.counts() == {"planned": 2, "ok": 0, "invalid": 0, "failed": 1}
        with pytest.raises(CampaignError, match="holds campaign"):
            reg.init_plan("t", "0" * 64, spec.plan())
    con = sqlite3.connect(tmp_path / "r.sqlite")
    with pytest.raises(sqlite3.IntegrityError):  # the schema itself forbids a second row
        con.execute("INSERT INTO runs (run_id, status, finished_utc) VALUES (?, 'ok', 'now')", (o["run_id"],))

# ------------------------------------------------------------------------------ metrics
def test_scale_slope_and_its_standard_error():
    # readings falling 3 mg per run: the slope is exact without noise
    assert scale_loss_per_run_mg([4, 5, 6, 7], [5.000, 4.997, 4.994, 4.991]) == pytest.approx(3.0, abs=1e-9)
    assert math.isnan(scale_loss_per_run_mg([4], [5.0]))
    # the closed form against the least-squares covariance sigma^2 (X^T X)^-1 computed numerically
    for n in (1, 2, 6, 20):
        x = np.column_stack([np.ones(n + 1), np.arange(n + 1)])
        se = 2.0 * math.sqrt(np.linalg.inv(x.T @ x)[1, 1])
        assert scale_slope_se_mg(n) == pytest.approx(se, rel=1e-12)

# ------------------------------------------------------------------------------ runner
def test_campaign_records_ok_invalid_and_failed_runs_and_resumes_nothing(tmp_path):
    # 0.2 MPa runs; 5 MPa (3226 N) is above the load cell: invalid; a wear coefficient 4000 times
    # Table 5-2's on a 2 mm sample wears it through in the first slide: failed with the diagnosis
    spec = campaign_from_dict({
        "campaign": {"name": "mixed", "base": "quickstart", "seed": 1},
        "overrides": TINY | {"sample": {"thickness_mm": 2.0}},
        "factors": [{"name": "pressure_mpa", "key": "test.nominal_pressure_mpa", "levels": [0.2, 5.0]},
                    {"name": "k_over_h", "key": "contact.wear_params.K_over_H", "levels": [0.25196, 1000.0]}]})
    rep = run_campaign(spec, tmp_path / "out", workers=1)
    assert rep.counts == {"planned": 4, "ok": 1, "invalid": 2, "failed": 1}
    rows = {(r["pressure_mpa"], r["k_over_h"]): r for r in read_results(tmp_path / "out")}
    ok = rows[(0.2, 0.25196)]
    assert ok["status"] == "ok" and 0.3 < ok["mean_cof"] < 3.0
    # the wear model's loss over the run's 2 m is the table's wear rate times 2 m
    assert ok["true_wear_rate_mg_per_m"] * ok["sliding_distance_m"] == pytest.approx(ok["true_loss_per_run_mg"])
    assert ok["sc_pressure_mpa"] == 0.2 and ok["sc_speed_mm_per_s"] == 100.0
    assert ok["peak_temp_c"] > 23.0 and ok["pitch_max_abs_rad"] > 0 and ok["cof_se"] > 0
    inv = rows[(5.0, 0.25196)]
    assert inv["status"] == "invalid" and "normal load" in inv["diagnosis"] and math.isnan(inv["mean_cof"])
    bad = rows[(0.2, 1000.0)]
    assert bad["status"] == "failed" and "worn through" in bad["diagnosis"]
    # CSV and Parquet hold the same table
    with open(tmp_path / "out" / "results.csv", newline="") as fh:
        csv_rows = list(csv.DictReader(fh))
    assert [r["run_id"] for r in csv_rows] == [r["run_id"] for r in read_results(tmp_path / "out")]
    assert set(COLUMNS) <= set(csv_rows[0])
    # started again: nothing left to run
    again = run_campaign(spec, tmp_path / "out", workers=1)
    assert again.ran_now == 0 and again.counts == rep.counts
    # --retry-failed: the three that did not finish run again (and fail again: same seeds)
    retry = run_campaign(spec, tmp_path / "out", workers=1, retry_failed=True)
    assert retry.ran_now == 3 and retry.counts == rep.counts

def test_dask_local_cluster_runs_the_same_as_inline(tmp_path):
    from distributed import Client, LocalCluster

    spec = _campaign([{"name": "p", "key": "test.nominal_pressure_mpa", "levels": [0.2]}])
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        run_campaign(spec, tmp_path / "dask", executor=client.get_executor(pure=False))
    run_campaign(spec, tmp_path / "inline", workers=1)
    a, b = read_results(tmp_path / "dask"), read_results(tmp_path / "inline")
    assert a[0]["status"] == "ok"
    assert a[0]["mean_cof"] == b[0]["mean_cof"] and a[0]["true_loss_per_run_mg"] == b[0]["true_loss_per_run_mg"]

# ------------------------------------------------------------------------------ CLI
def test_cli_campaign_runs_and_bad_input_is_one_line(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text('[campaign]\nbase = "quickstart"\n[overrides]\ntest.n_runin_runs = 0\ntest.n_measured_runs = 1\n'
                 'contact.nx = 4\ncontact.ny = 4\n[[factors]]\nname = "p"\nkey = "test.nominal_pressure_mpa"\n'
                 'levels = [0.2]\n')
    assert main(["campaign", str(f), "--out", str(tmp_path / "o"), "--workers", "1", "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert "1 ok, 0 invalid, 0 failed of 1 planned" in out and "results.parquet" in out
    g = tmp_path / "bad.toml"
    g.write_text('[campaign]\nbase = "quickstart"\n[[factors]]\nname = "p"\nkey = "test.nominal_pressure_mpa"\n'
                 'levels = "high"\n')
    assert main(["campaign", str(g), "--out", str(tmp_path / "o2")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "levels" in err and str(g) in err

def test_cli_unreachable_scheduler_is_one_line(tmp_path, capsys, monkeypatch):
    import lft_twin.campaign.runner as runner

    monkeypatch.setattr(runner, "SCHEDULER_TIMEOUT_S", 1.0)
    assert main(["campaign", "doe_temperature", "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip()
    assert "cannot connect" in err and err.count("\n") == 0

def test_resume_records_a_finished_folder_without_rerunning_and_drops_dead_temporaries(tmp_path):
    # the two states a kill can leave: a run folder renamed into place whose registry row was not
    # committed yet, and a temporary folder of a worker that died
    spec = _campaign([{"name": "p", "key": "test.nominal_pressure_mpa", "levels": [0.2]}])
    out = tmp_path / "o"
    first = run_campaign(spec, out, workers=1)
    con = sqlite3.connect(out / "registry.sqlite")
    con.execute("DELETE FROM runs")
    con.commit()
    con.close()
    dead = subprocess_dead_pid()
    stale = out / "runs" / f".tmp-p0000-r0-{dead}-deadbeef"
    stale.mkdir()
    (stale / "summary.json").write_text("{")  # a half-written file
    again = run_campaign(spec, out, workers=1)
    assert again.ran_now == 0 and again.counts == first.counts  # recorded from the folder, not rerun
    assert not stale.exists()

def subprocess_dead_pid() -> int:
    """The pid of a process that has ended."""
    import subprocess
    import sys

    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid

def test_decimated_recording_is_written(tmp_path):
    spec = _campaign([{"name": "p", "key": "test.nominal_pressure_mpa", "levels": [0.2]}], record="decimated")
    run_campaign(spec, tmp_path / "d", workers=1)
    rrd = tmp_path / "d" / "runs" / "p0000-r0" / "recording.rrd"
    assert rrd.is_file() and rrd.stat().st_size > 0
    with pytest.raises(CampaignError, match="unknown recording"):
        _campaign([{"name": "p", "key": "test.nominal_pressure_mpa", "levels": [0.2]}], record="some")

def test_slide_speed_counts_the_distance_a_fast_forward_jump_left_out_of_the_log():
    # a 2 m slide at 0.1 m/s logged at 500 Hz with a ramp: 0.4 m of ramp at 0.05 m/s, then 0.4 m at
    # 0.1 m/s logged and 1.2 m jumped (not logged) at 0.1 m/s. By hand: int v dx / L =
    # (0.4 * 0.05 + 1.6 * 0.1) / 2 = 0.09 m/s.
    from types import SimpleNamespace

    from lft_twin.campaign.metrics import run_metrics
    from lft_twin.controllers.sequence import SequenceState
    from lft_twin.records import RunSummary, SeriesLog
    from lft_twin.scenario import load_scenario

    sc = load_scenario("quickstart")
    dt = 1.0 / sc.controller.daq_rate_hz
    v = np.concatenate([np.full(int(round(0.4 / 0.05 / dt)), 0.05), np.full(int(round(0.4 / 0.1 / dt)), 0.1)])
    n = v.size
    sig = {"run_index": np.zeros(n), "sequence_state": np.full(n, int(SequenceState.SLIDE)),
           "carriage_vel_m_per_s": v, "carriage_pos_m": np.cumsum(v) * dt}
    run = RunSummary(0, False, 1.0, 0.5, 7.0, 5.9, 30.0, 1.0)
    res = SimpleNamespace(runs=[run], series=SeriesLog(np.arange(n) * dt, sig), patch=None, sim_time_s=30.0,
                          wall_time_s=1.0)
    m = run_metrics(SimpleNamespace(scenario=sc, result=res, error_estimate=None))
    assert m["slide_speed_mm_per_s"] == pytest.approx(90.0, rel=1e-9)


def test_pool_starts_the_longest_runs_first():
    """The Table 3-3 plan started slowest speed first (5 mm/s: a 400 s slide per run), ties in the
    plan's randomised order, every run exactly once."""
    from lft_twin.campaign.runner import longest_first

    spec = load_campaign("doe_table_3_3")
    plan = spec.plan()
    order = longest_first(spec, plan)
    speeds = [spec.scenario(r).test.sliding_speed_m_per_s for r in order]
    assert speeds == sorted(speeds)
    assert sorted(r.run_id for r in order) == sorted(r.run_id for r in plan)
    first = [r.order_index for r in order if spec.scenario(r).test.sliding_speed_m_per_s == speeds[0]]
    assert first == sorted(first)
