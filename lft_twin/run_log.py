"""What the co-simulation loop keeps: the per-loop signal log, poses, patch snapshots, and the
bookkeeping that turns the controller's loop records into per-run figures.

Both are *publish* side only: they read the plant and the controller's record and never change
the simulation's state (the one exception, the end-of-run mass update, is a callback the loop
passes in and owns).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from lft_twin.contact import kernel as K
from lft_twin.controllers.sequence import SequenceState
from lft_twin.records import PatchLog, PoseLog, RunSummary, SeriesLog

#: Minimum normal load for a COF sample to count, N (assumed: below it the ratio is noise).
COF_MIN_NORMAL_N = 5.0
#: Time after each setpoint change that the load-step program leaves out of the RMS error, s (assumed).
LOAD_STEP_SETTLE_S = 0.5
#: Columns of the per-loop log (time first, then names of :data:`lft_twin.records.SIGNALS`).
LOG_COLUMNS = ("t", "normal_force_n", "normal_setpoint_n", "regulator_cmd_v", "chamber_pressure_pa",
               "friction_force_n", "cof", "carriage_pos_m", "carriage_vel_m_per_s", "servo_torque_nm",
               "fixture_pitch_rad", "sample_temp_c", "sequence_state", "run_index")
#: Names of the ``sequence_state`` codes (0: the load-step program).
STATE_NAMES = {int(s): s.name for s in SequenceState} | {0: "LOAD_STEPS"}


def cof_of(rec) -> float:
    """Friction over normal load of a loop record (0 below :data:`COF_MIN_NORMAL_N`)."""
    return rec.friction_load_n / rec.normal_load_n if rec.normal_load_n > COF_MIN_NORMAL_N else 0.0


class SeriesRecorder:
    """Signals at every controller loop, poses and patch snapshots at their own periods.

    Parameters
    ----------
    sim : lft_twin.sim.Simulation
        The built simulation (read only).
    pose_every, patch_every : int
        Periods in physics steps of the pose and patch snapshots.
    """

    def __init__(self, sim, *, pose_every: int, patch_every: int):
        m, d, ix = sim.model, sim.data, sim.scene.index
        self._sim = sim
        self._qpos, self._qvel, self._scal = d.qpos, d.qvel, sim.arrays["scal"]
        self._xpos, self._xquat = d.xpos, d.xquat
        self._pressure = sim.arrays["out_pressure"]
        self._arm_q = int(m.jnt_qposadr[ix.arm_joint]) if ix.arm_joint >= 0 else -1
        self._arm_v = int(m.jnt_dofadr[ix.arm_joint]) if ix.arm_joint >= 0 else -1
        # with the compliant screw the arm's slide is relative to the nut: the carriage is at nut + arm
        self._nut_q = int(m.jnt_qposadr[ix.nut_joint]) if ix.nut_joint >= 0 else -1
        self._nut_v = int(m.jnt_dofadr[ix.nut_joint]) if ix.nut_joint >= 0 else -1
        self._pitch_q = int(m.jnt_qposadr[ix.pitch_joint]) if ix.pitch_joint >= 0 else -1
        self._has_cyl = ix.cylinder_actuator >= 0
        self._has_patch = ix.sample_body >= 0
        self._ambient_c = sim.scenario.test.ambient_temp_c
        self.pose_every, self.patch_every = pose_every, patch_every
        self.rows: list[tuple] = []  # one tuple per loop, columns LOG_COLUMNS
        self._blocks: list[np.ndarray] = []  # earlier rows as (n, len(LOG_COLUMNS)) arrays, in order
        self.pose_t: list[float] = []
        self.pose_q: list[np.ndarray] = []
        self.patch_t: list[float] = []
        self.patch_p: list[np.ndarray] = []
        self.wear_t: list[float] = []
        self.wear_d: list[np.ndarray] = []

    def loop(self, t: float, rec, cof: float) -> None:
        """Log one controller loop."""
        sim, q, v = self._sim, self._qpos, self._qvel
        self.rows.append((t, rec.normal_load_n, rec.setpoint_n, rec.regulator_cmd_v,
                          sim.pneumatic.chamber_pressure_gauge_pa if self._has_cyl else 0.0, rec.friction_load_n, cof,
                          (float(q[self._arm_q]) if self._arm_q >= 0 else 0.0)
                          + (float(q[self._nut_q]) if self._nut_q >= 0 else 0.0),
                          (float(v[self._arm_v]) if self._arm_v >= 0 else 0.0)
                          + (float(v[self._nut_v]) if self._nut_v >= 0 else 0.0), float(self._scal[K.SC_TORQUE]),
                          float(q[self._pitch_q]) if self._pitch_q >= 0 else 0.0,
                          sim.thermal.state.layer_c if sim.thermal else self._ambient_c, rec.state, rec.run_index))

    def add_block(self, rows: np.ndarray, pose_t: np.ndarray, pose_q: np.ndarray, patch_t: np.ndarray,
                  patch_p: np.ndarray) -> None:
        """Log what a compiled segment logged (copies): loop rows ``(n, len(LOG_COLUMNS))``, pose
        times and ``(n, nbody, 7)`` poses, patch times and ``(n, N)`` pressures."""
        if len(rows):
            self._flush_rows()
            self._blocks.append(rows.copy())
        if len(pose_t):
            self.pose_t.extend(pose_t.tolist())
            self.pose_q.extend(pose_q.copy())
        if len(patch_t):
            self.patch_t.extend(patch_t.tolist())
            self.patch_p.extend(patch_p.copy())

    def _flush_rows(self) -> None:
        if self.rows:
            self._blocks.append(np.asarray(self.rows, dtype=float).reshape(len(self.rows), len(LOG_COLUMNS)))
            self.rows.clear()

    def snapshots(self, k: int, t: float) -> None:
        """Poses and patch pressure when their periods come round (``k``: physics step)."""
        if k % self.pose_every == 0:
            self.pose_t.append(t)
            self.pose_q.append(np.concatenate([self._xpos, self._xquat], axis=1))
        if self._has_patch and k % self.patch_every == 0:
            self.patch_t.append(t)
            self.patch_p.append(self._pressure.copy())

    def wear_profile(self, t: float, depth_m: np.ndarray) -> None:
        """Keep the wear depth of every node at the end of a run."""
        self.wear_t.append(t)
        self.wear_d.append(depth_m.copy())

    def series(self) -> SeriesLog:
        """The signal log as columns."""
        self._flush_rows()
        table = np.concatenate(self._blocks) if self._blocks else np.zeros((0, len(LOG_COLUMNS)))
        self._blocks = [table]
        return SeriesLog(table[:, 0].copy(), {c: table[:, i].copy() for i, c in enumerate(LOG_COLUMNS) if i > 0},
                         state_names=dict(STATE_NAMES))

    def poses(self) -> PoseLog:
        """Body poses with the boxes that draw each body."""
        import mujoco

        m = self._sim.model
        q = np.asarray(self.pose_q).reshape(len(self.pose_t), m.nbody, 7)
        bodies, boxes = {}, {}
        for b in range(m.nbody):
            geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
            if not geoms:
                continue
            name = m.body(b).name or "world"
            bodies[name] = q[:, b, :]
            boxes[name] = [(m.geom_size[g].copy(), m.geom_pos[g].copy(), m.geom_rgba[g].copy()) for g in geoms]
        return PoseLog(np.asarray(self.pose_t), bodies, boxes)

    def patch(self) -> PatchLog | None:
        """Patch snapshots and the wear profile after each run (None without a sample)."""
        if not self._has_patch:
            return None
        grid = self._sim.grid
        return PatchLog(grid.local_m[:, :2].copy(), grid.shape, np.asarray(self.patch_t),
                        np.asarray(self.patch_p).reshape(len(self.patch_t), grid.n), np.asarray(self.wear_t),
                        np.asarray(self.wear_d).reshape(len(self.wear_t), grid.n))

    def take(self) -> tuple[SeriesLog, PoseLog, PatchLog | None]:
        """What was logged since the last ``take`` (series, poses, patch), and forget it: a long
        series hands its logs on run by run, so memory does not grow with the number of runs."""
        out = (self.series(), self.poses(), self.patch())
        for buf in (self.rows, self._blocks, self.pose_t, self.pose_q, self.patch_t, self.patch_p, self.wear_t,
                    self.wear_d):
            buf.clear()
        return out


@dataclass
class _Accumulator:
    """Sums over a run's steady window."""

    t_start_s: float
    wall_start_s: float
    cof_sum: float = 0.0
    err2_sum: float = 0.0
    pitch_sum: float = 0.0
    n: int = 0
    peak_temp_c: float = float("nan")

    def add(self, cof: float, error_n: float, pitch_rad: float = 0.0) -> None:
        self.cof_sum += cof
        self.err2_sum += error_n * error_n
        self.pitch_sum += pitch_rad
        self.n += 1

    @property
    def mean_pitch_mrad(self) -> float:
        return 1e3 * self.pitch_sum / self.n if self.n else float("nan")

    @property
    def mean_cof(self) -> float:
        return self.cof_sum / self.n if self.n else float("nan")

    @property
    def rms_error_n(self) -> float:
        return math.sqrt(self.err2_sum / self.n) if self.n else float("nan")


class RunBook:
    """Per-run figures from the controller's loop records.

    A run ends when the sequence accepts the scale reading (event ``run_end``); its simulated time
    runs from the end of the previous run (or the start of the series), so it includes homing,
    loading, the slide, the move to the scale and the weighing. The steady window is the part of
    the slide between ``window_m`` (positions, m). For the load-step program the whole series is
    one run and the RMS error leaves out :data:`LOAD_STEP_SETTLE_S` after each setpoint change.

    Parameters
    ----------
    load_steps : bool
        The program is the load-step program.
    window_m : (float, float)
        Steady window along the track, m.
    wear : WearComponent or None
        For the mass loss of each run.
    on_slide_end : callable
        Called with the time when a slide ends (the loop applies the mass loss and keeps the
        wear profile).
    on_run : callable or None
        Called with each :class:`RunSummary`.
    """

    def __init__(self, *, load_steps: bool, window_m, wear, on_slide_end, on_run=None):
        self.load_steps = load_steps
        self.window_m = window_m
        self.wear = wear
        self.on_slide_end = on_slide_end
        self.on_run = on_run
        self.runs: list[RunSummary] = []
        self.stop_reason = "time limit"
        self._acc = _Accumulator(0.0, time.perf_counter())
        self._prev_state = None
        self._last_sp = None
        self._sp_change_t = 0.0
        self.done_t: float | None = None

    def observe(self, t: float, rec, cof: float, *, temp_c: float = math.nan, pitch_rad: float = math.nan) -> bool:
        """Take one loop record (and the sample's contact-layer temperature, degC, and the fixture
        pitch, rad, at the same loop); returns True when the routine has ended (stopped to IDLE)."""
        state = rec.state
        acc = self._acc
        if not temp_c <= acc.peak_temp_c:  # also replaces the initial nan
            acc.peak_temp_c = temp_c
        if self.load_steps:
            if rec.setpoint_n != self._last_sp:
                self._last_sp, self._sp_change_t = rec.setpoint_n, t
            if rec.setpoint_n > 0 and t - self._sp_change_t >= LOAD_STEP_SETTLE_S:
                acc.add(0.0, rec.normal_load_n - rec.setpoint_n)
            return False
        if state == SequenceState.SLIDE and self.window_m[0] <= rec.position_m <= self.window_m[1]:
            acc.add(cof, rec.normal_load_n - rec.setpoint_n, pitch_rad)
        if rec.event == "run_start" and self.wear is not None:
            self.wear.state.run_loss_mg = 0.0
        if self._prev_state == SequenceState.SLIDE and state != SequenceState.SLIDE:
            self.on_slide_end(t)
        if rec.event == "run_end":
            now = time.perf_counter()
            self._emit(RunSummary(run_index=rec.run_index, run_in=rec.run_in, mean_cof=acc.mean_cof,
                                  normal_rms_error_n=acc.rms_error_n,
                                  mass_loss_mg=self.wear.state.run_loss_mg if self.wear else float("nan"),
                                  scale_mass_g=rec.scale_mass_g, sim_time_s=t - acc.t_start_s,
                                  wall_time_s=now - acc.wall_start_s, end_t_s=t, peak_temp_c=acc.peak_temp_c,
                                  mean_pitch_mrad=acc.mean_pitch_mrad))
            self._acc = _Accumulator(t, now)
        if rec.event and rec.event.startswith("fault:"):
            self.stop_reason = rec.event
        if state == SequenceState.DONE and self.done_t is None:
            self.done_t = t
        ended = state == SequenceState.IDLE and self._prev_state == SequenceState.STOPPING
        self._prev_state = state
        return ended

    def finish(self, t_end: float) -> None:
        """Close the series (the load-step program's single run)."""
        if self.load_steps:
            acc = self._acc
            self._emit(RunSummary(run_index=0, run_in=False, mean_cof=float("nan"), normal_rms_error_n=acc.rms_error_n,
                                  mass_loss_mg=self.wear.state.total_loss_mg if self.wear else 0.0,
                                  scale_mass_g=float("nan"), sim_time_s=t_end,
                                  wall_time_s=time.perf_counter() - acc.wall_start_s, end_t_s=t_end))

    def _emit(self, summary: RunSummary) -> None:
        self.runs.append(summary)
        if self.on_run is not None:
            self.on_run(summary)
