"""Physics-rate benchmark of the twin: bare ``mj_step`` vs the compiled kernel vs the full twin loop.

Run ``python benchmarks/bench_step.py [--seconds S] [--nx 16 --ny 16]``. Everything is measured in
ONE process on ONE compiled model (the quickstart scenario's full rig scene), from a state where the
sample is loaded and sliding, and reported as steps per wall second and as ratios between the lines
(the ratios are what carries over between machines; the absolute figures do not). Figures only: this
script asserts nothing about speed. See ``benchmarks/README.md``.

Method
------
1. Warm-up: build the :class:`~lft_twin.sim.Simulation` and run the full twin from t = 0 into the
   first slide (this also loads or compiles the numba kernel). Snapshot ``mjData`` (copy semantics,
   ``mj_copyData``), the kernel's arrays and the model fields the twin writes.
2. Bare ``mj_step`` (Python loop, and ``nstep=``) and the kernel alone (``run_chunk`` with 2 and 200
   steps per call) each run in segments of ``SEGMENT_STEPS`` steps; before every segment the snapshot
   is restored (outside the timed region), so every line steps the same physical state: sample pressed
   and sliding at the test speed. Bare ``mj_step`` holds the patch force (``xfrc_applied``), the servo
   torque and the friction damper at their snapshot values; the kernel recomputes them every step.
3. The full twin (``Simulation.run``) continues the same slide for a fixed simulated interval per
   repeat; its rate is ``result.steps / result.wall_time_s`` (build and compile excluded). It runs
   with the default operator: its start press at 0.01-0.05 s of every ``run`` call (each restarts
   the clock at 0) falls in SLIDE, where the sequence ignores it; a custom operator would keep the
   loop readable (the compiled loop runs only where no Python hand is on the buttons).

Each line is timed 3 times (repeats interleaved across the lines); the best (minimum time) is shown.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
import tomllib

import mujoco
import numba
import numpy as np

from lft_twin.contact import kernel as K
from lft_twin.controllers.sequence import SequenceState
from lft_twin.scenario import load_scenario, scenario_from_dict
from lft_twin.sim import Simulation

#: Steps per restored segment for the bare-step and kernel lines: 1 s simulated (0.1 m of sliding at the
#: quickstart's 100 mm/s), short enough that the frozen-input bare step stays in the sliding state.
SEGMENT_STEPS = 2000
#: Steps per call of ``mj_step(nstep=...)``, same as the larger kernel chunk.
NSTEP = 200
#: Kernel chunk sizes: the twin's own tick (2 steps: the 1 kHz components at dt = 0.5 ms) and a long chunk.
KERNEL_CHUNKS = (2, 200)
#: Repeats per line; the best (minimum time) is reported.
REPEATS = 3
#: Simulated time kept free before the end of the slide (deceleration ramp), s.
SLIDE_END_MARGIN_S = 1.0
#: Bounds on the full-twin interval per repeat, s simulated.
TWIN_INTERVAL_MIN_S, TWIN_INTERVAL_MAX_S = 0.05, 6.0
#: Warm-up, s simulated: the quickstart's first slide starts at about 4.7 s, so this is about 1.3 s into it
#: (the S-curve ramp to the test speed is long over) with about 18 s of the slide left.
WARMUP_S = 6.0

#: Model fields the twin's kernel and components write (restored around the bare/kernel segments).
MODEL_FIELDS = ("actuator_biasprm", "tendon_frictionloss", "jnt_stiffness", "body_mass", "body_inertia")


def _scenario(nx: int, ny: int):
    sc = load_scenario("quickstart")
    if (nx, ny) == (sc.contact.nx, sc.contact.ny):
        return sc
    with open(sc.source, "rb") as f:
        d = tomllib.load(f)
    d.setdefault("contact", {}).update(nx=nx, ny=ny)
    return scenario_from_dict(d, source=sc.source)


def _model_fields(m) -> dict:
    return {k: getattr(m, k).copy() for k in MODEL_FIELDS}


def _set_model_fields(m, fields: dict) -> None:
    for k, v in fields.items():
        getattr(m, k)[...] = v


class _Bench:
    """Snapshot of the sliding state and the timed lines."""

    def __init__(self, sim: Simulation):
        self.sim = sim
        m = self.m = sim.model
        self.snap = mujoco.MjData(m)
        mujoco.mj_copyData(self.snap, m, sim.data)
        self.snap_model = _model_fields(m)
        self.snap_arrays = {k: v.copy() for k, v in sim.arrays.items()}
        self.work = mujoco.MjData(m)
        self.work_arrays = {k: v.copy() for k, v in sim.arrays.items()}
        ix = sim.scene.index
        self.arm_q = int(m.jnt_qposadr[ix.arm_joint])
        self.arm_v = int(m.jnt_dofadr[ix.arm_joint])
        self.end_v: dict[str, float] = {}
        self.end_fn: dict[str, float] = {}

    def _restore(self) -> None:
        mujoco.mj_copyData(self.work, self.m, self.snap)
        _set_model_fields(self.m, self.snap_model)
        for k, v in self.snap_arrays.items():
            np.copyto(self.work_arrays[k], v)

    def _note_end(self, name: str) -> None:
        self.end_v[name] = float(self.work.qvel[self.arm_v])
        self.end_fn[name] = float(self.work.xfrc_applied[self.sim.scene.index.sample_body, 2])

    def bare_loop(self, n_seg: int) -> float:
        m, d, step = self.m, self.work, mujoco.mj_step
        total = 0.0
        for _ in range(n_seg):
            self._restore()
            t0 = time.perf_counter()
            for _ in range(SEGMENT_STEPS):
                step(m, d)
            total += time.perf_counter() - t0
        self._note_end("bare")
        return total

    def bare_nstep(self, n_seg: int) -> float:
        m, d, step = self.m, self.work, mujoco.mj_step
        calls = SEGMENT_STEPS // NSTEP
        total = 0.0
        for _ in range(n_seg):
            self._restore()
            t0 = time.perf_counter()
            for _ in range(calls):
                step(m, d, nstep=NSTEP)
            total += time.perf_counter() - t0
        self._note_end("nstep")
        return total

    def kernel(self, n_seg: int, chunk: int) -> float:
        m, d, a, sim = self.m, self.work, self.work_arrays, self.sim
        s1, s2, mp, dp = sim._step1, sim._step2, m._address, d._address
        run_chunk = K.run_chunk
        calls = SEGMENT_STEPS // chunk
        total = 0.0
        for _ in range(n_seg):
            self._restore()
            t0 = time.perf_counter()
            for _ in range(calls):
                status = run_chunk(s1, s2, mp, dp, chunk,
                                   d.qpos, d.qvel, d.xpos, d.xmat, d.xipos, d.cvel, d.subtree_com,
                                   d.actuator_velocity, d.ctrl, d.xfrc_applied, m.actuator_biasprm,
                                   a["ix"], a["prm"], a["node_local"], a["wear_depth"], a["node_k"], a["node_c"],
                                   a["node_area"], a["mu"], a["regions"], a["out_pressure"], a["out_pen"],
                                   a["out_speed"], a["scal"], a["drive_state"], a["ref_pos"], a["ref_vel"],
                                   a["ref_i"], a["work"])
                if status != 0:
                    raise RuntimeError(f"kernel stopped with status {status} (n={chunk})")
            total += time.perf_counter() - t0
        self._note_end(f"kernel{chunk}")
        return total


def _segments_for(seconds: float, probe_s_per_step: float) -> int:
    return max(1, int(round(seconds / (probe_s_per_step * SEGMENT_STEPS))))


def main(argv=None) -> int:
    """Run the benchmark and print the table (returns the exit status, 0)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0,
                    help="target wall time of one timed repeat of each line, s (default 1.0; total about 15 s)")
    ap.add_argument("--nx", type=int, default=16, help="contact patch nodes along the sliding direction")
    ap.add_argument("--ny", type=int, default=16, help="contact patch nodes across")
    args = ap.parse_args(argv)
    S = float(args.seconds)
    t_start = time.perf_counter()

    print("lft-twin physics-rate benchmark (benchmarks/bench_step.py)")
    ncpu_aff = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"environment: python {platform.python_version()}, {platform.machine()}, cpu_count {os.cpu_count()} "
          f"(usable {ncpu_aff}), numpy {np.__version__}, mujoco {mujoco.__version__}, numba {numba.__version__}")

    sc = _scenario(args.nx, args.ny)
    t0 = time.perf_counter()
    sim = Simulation(sc)
    build_s = time.perf_counter() - t0
    m = sim.model
    print(f"scene: quickstart full rig, nbody {m.nbody}, njnt {m.njnt}, nv {m.nv}, nu {m.nu}, "
          f"timestep {m.opt.timestep * 1e3:g} ms, integrator {mujoco.mjtIntegrator(m.opt.integrator).name}")
    print(f"patch: {sim.patch_params.nx} x {sim.patch_params.ny} = {sim.grid.n} nodes")

    # ---- warm-up: the full twin from t = 0 into the first slide (loads/compiles the kernel). One call:
    # Simulation.run restarts its clock at 0, so the run to the snapshot must be a single call.
    speed = sc.test.sliding_speed_m_per_s
    slide_len_s = sim.scene.layout.sliding_distance_m / speed
    t0 = time.perf_counter()
    r = sim.run(max_sim_time_s=WARMUP_S)
    warm_s = time.perf_counter() - t0
    st = r.series.signals["sequence_state"]
    i_slide = np.flatnonzero(st == int(SequenceState.SLIDE))
    if i_slide.size == 0 or int(st[-1]) != int(SequenceState.SLIDE):
        raise RuntimeError(f"the warm-up run did not end in SLIDE at {WARMUP_S} s simulated; cannot benchmark")
    t_slide0 = float(r.series.t_s[i_slide[0]])
    t_snap = r.sim_time_s
    b = _Bench(sim)
    v0 = float(sim.data.qvel[b.arm_v])
    x0 = float(sim.data.qpos[b.arm_q])
    fn0 = float(sim.data.xfrc_applied[sim.scene.index.sample_body, 2])
    print(f"warm-up: build {build_s:.2f} s; full twin from 0 to {t_snap:.3f} s simulated (slide began at "
          f"{t_slide0:.3f} s) in {warm_s:.2f} s wall, numba kernel compiled or loaded from cache")
    print(f"snapshot state: SLIDE, carriage x {x0:.4f} m, v {v0:.4f} m/s (test speed {speed:g}), patch normal "
          f"force {fn0:.1f} N, nefc {sim.data.nefc}, ncon {sim.data.ncon}")

    # ---- probes (one segment each) to size the repeats
    lines = [("mj_step, Python loop", lambda n: b.bare_loop(n)),
             (f"mj_step(nstep={NSTEP})", lambda n: b.bare_nstep(n))]
    lines += [(f"kernel run_chunk n={c}", (lambda c: lambda n: b.kernel(n, c))(c)) for c in KERNEL_CHUNKS]
    nseg = {}
    for name, fn in lines:
        fn(1)  # first call: warms caches and any lazy dispatch
        nseg[name] = _segments_for(S, fn(1) / SEGMENT_STEPS)
    # twin interval: sized from a short probe run, bounded by what is left of the slide
    _set_model_fields(m, b.snap_model)
    rp = sim.run(max_sim_time_s=0.2)
    twin_model = _model_fields(m)
    twin_s_per_step = rp.wall_time_s / max(rp.steps, 1)
    t_used = t_snap + rp.sim_time_s
    room_s = (t_slide0 + slide_len_s - SLIDE_END_MARGIN_S - t_used) / REPEATS
    want_s = S / twin_s_per_step * sim.dt_s
    twin_interval_s = max(TWIN_INTERVAL_MIN_S, min(want_s, TWIN_INTERVAL_MAX_S, room_s))
    twin_interval_s = math.floor(twin_interval_s / (2 * sim.dt_s)) * 2 * sim.dt_s
    twin_name = "full twin Simulation.run"

    # ---- timed repeats, interleaved across the lines
    best: dict[str, tuple[float, int]] = {}  # name -> (min time s, steps)
    twin_ok = True
    twin_v = []
    for _rep in range(REPEATS):
        for name, fn in lines:
            dt_wall = fn(nseg[name])
            steps = nseg[name] * SEGMENT_STEPS
            if name not in best or dt_wall < best[name][0]:
                best[name] = (dt_wall, steps)
        _set_model_fields(m, twin_model)  # the twin's own values (the segments above restored the snapshot's)
        rr = sim.run(max_sim_time_s=twin_interval_s)
        twin_model = _model_fields(m)
        sst = rr.series.signals["sequence_state"]
        twin_ok &= bool(np.all(sst == int(SequenceState.SLIDE)))
        twin_v.append(float(np.mean(rr.series.signals["carriage_vel_m_per_s"])))
        if twin_name not in best or rr.wall_time_s / rr.steps < best[twin_name][0] / best[twin_name][1]:
            best[twin_name] = (rr.wall_time_s, rr.steps)
        t_used += rr.sim_time_s

    print(f"state check (end of a segment): carriage v " +
          ", ".join(f"{k} {v:.4f}" for k, v in b.end_v.items()) + " m/s; patch force " +
          ", ".join(f"{k} {v:.1f}" for k, v in b.end_fn.items()) + " N")
    print(f"full twin: {REPEATS} consecutive intervals of {twin_interval_s:g} s simulated in the same slide "
          f"(ends at {t_used:.2f} s of {t_slide0 + slide_len_s:.2f} s), all SLIDE: {twin_ok}, mean carriage v "
          + ", ".join(f"{v:.4f}" for v in twin_v) + " m/s")

    # ---- table
    rate = {k: steps / t for k, (t, steps) in best.items()}
    ref_loop = rate["mj_step, Python loop"]
    ref_nstep = rate[f"mj_step(nstep={NSTEP})"]
    print()
    print(f"best of {REPEATS} (minimum time) per line; ratio = this line's steps/s / the reference's steps/s")
    hdr = f"{'line':<28} {'steps':>9} {'steps/s':>11} {'us/step':>9} {'vs mj_step loop':>16} {'vs mj_step(nstep)':>18}"
    print(hdr)
    print("-" * len(hdr))
    for name in [n for n, _ in lines] + [twin_name]:
        t, steps = best[name]
        rs = rate[name]
        print(f"{name:<28} {steps:>9d} {rs:>11.0f} {1e6 / rs:>9.2f} {rs / ref_loop:>16.3f} {rs / ref_nstep:>18.3f}")
    print(f"\ntotal benchmark wall time {time.perf_counter() - t_start:.1f} s (--seconds {S:g})")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
