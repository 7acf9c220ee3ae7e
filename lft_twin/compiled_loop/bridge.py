"""When the compiled loop may run, and the copy of the Python objects' state into it and back.

:class:`CompiledLoop` is built once per :class:`~lft_twin.sim.Simulation`. It refuses (with a
reason, :attr:`CompiledLoop.unsupported`) a simulation with a part it has no compiled mirror for:
another controller program than the test sequence, loop jitter, a friction law other than Savkoor,
a wear law other than the semi-empirical one, or a component it does not know. Then the readable
loop runs alone.

Before each segment, :meth:`CompiledLoop.segment` derives the sequence's exit conditions from its
state (:meth:`CompiledLoop._exits`): the earliest time any of its timers could fire, whether the
drive's in-position line must stay as it is, and a band test on the normal-load reading; and from
the fast-forward's state the step at which its ``plan`` must run in Python. It copies the state
of the PID, the pneumatic chain, the track lift, the temperatures, the wear and run-book sums, the
noise blocks' positions and the drive's line into the segment's arrays, runs the segment, and
copies everything back, the log rows, poses and patch snapshots included. Python objects stay the
one place of the state; the arrays are a working copy for one segment.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from lft_twin.compiled_loop import mirrors as M
from lft_twin.compiled_loop import segment as S
from lft_twin.components import (SCALE_LINE_PERIOD_S, CarriageDragComponent, FrictionLawComponent, PneumaticComponent, ScaleComponent,
                                 ScrewStiffnessComponent, ServoDriveComponent, ThermalComponent, TrackLiftComponent,
                                 WearComponent)
from lft_twin.controllers import daq as ch
from lft_twin.controllers.main_vi import DRIVE_COMMAND_DO, MainVi, MainViRecord
from lft_twin.controllers.sequence import SequenceState
from lft_twin.fast_forward import HOLD_REST_TOLERANCE
from lft_twin.laws.friction import Savkoor
from lft_twin.run_log import COF_MIN_NORMAL_N
from lft_twin.contact.kernel import SC_FAIL_STEP
from lft_twin.errors import LftTwinError

#: Loop iterations per segment at most (250 DAQ loops, 0.5 s at 500 Hz): each segment costs a few
#: tens of microseconds of copying in and out, and the loop checks MuJoCo's warnings after each.
SEGMENT_ITERATIONS = 250
#: Exit times are taken this much early, s, so that a timer compared as ``t - t0 >= T`` in the
#: sequence is never passed by ``t >= t0 + T`` rounding the other way (an early exit costs one
#: Python iteration).
EXIT_MARGIN_S = 1e-9

_S = SequenceState
_KINDS = {ServoDriveComponent: S.KIND_SERVO, CarriageDragComponent: S.KIND_DRAG, ScrewStiffnessComponent: S.KIND_SCREW,
          TrackLiftComponent: S.KIND_LIFT, PneumaticComponent: S.KIND_PNEUMATIC, FrictionLawComponent: S.KIND_FRICTION,
          WearComponent: S.KIND_WEAR, ThermalComponent: S.KIND_THERMAL, ScaleComponent: S.KIND_SCALE}
_DRIVE_PULSES = tuple(DRIVE_COMMAND_DO.values())
_NEVER = int(np.iinfo(np.int64).max)


def _uses_move_done(state: SequenceState, phase: int) -> bool:
    """Whether the sequence's step in this state reads "motion complete" (and marks the drive seen moving)."""
    return state in (_S.HOME_RAISED, _S.SLIDE, _S.TO_SCALE) or (state in (_S.RETURN, _S.STOPPING) and phase == 1)


class CompiledLoop:
    """The compiled loop of one simulation (see the module docstring).

    Parameters
    ----------
    sim : lft_twin.sim.Simulation
        The built simulation (its objects stay the owners of the state).
    """

    def __init__(self, sim):
        self.sim = sim
        self.unsupported = self._unsupported()
        if self.unsupported is None:
            self._build()

    # ------------------------------------------------------------------------------------- build
    def _unsupported(self) -> str | None:
        sim = self.sim
        if not isinstance(sim.controller, MainVi):
            return "the controller program is not the test sequence"
        if sim.scenario.controller.jitter_s > 0:
            return "the controller loop has jitter"
        if sim.thermal is None:
            return "the scene has no sample"
        for c in sim.components:
            if type(c) not in _KINDS:
                return f"component '{c.name}' has no compiled mirror"
            if isinstance(c, FrictionLawComponent) and type(c.law) is not Savkoor:
                return f"friction law {type(c.law).__name__} has no compiled path"
            if isinstance(c, WearComponent) and c.fast_law is None:
                return f"wear law {type(c.law).__name__} has no compiled path"
        return None

    def _build(self) -> None:
        sim = self.sim
        m, ix = sim.model, sim.scene.index
        comps = sim.components
        self.kinds = np.array([_KINDS[type(c)] for c in comps], np.int64)
        self.periods = np.array(sim._periods, np.int64)
        self.period_s = np.array([c.period_s for c in comps], float)
        self.next_due = np.zeros(len(comps), np.int64)
        self.by_kind = {_KINDS[type(c)]: c for c in comps}
        ip = self.ip = np.full(S.IP_SIZE, -1, np.int64)
        fp = self.fp = np.zeros(S.FP_SIZE)
        self.fs = np.zeros(S.FS_SIZE)
        self.ist = np.zeros(S.IST_SIZE, np.int64)
        ip[S.IP_NORMAL_ADR] = ix.normal_cell_sensor_adr
        ip[S.IP_CELL_Q] = int(m.jnt_qposadr[ix.cell_joint]) if ix.cell_joint >= 0 else -1
        drive = ix.nut_joint if ix.nut_joint >= 0 else ix.arm_joint
        ip[S.IP_DRIVE_Q] = int(m.jnt_qposadr[drive]) if drive >= 0 else -1
        if ix.extension_joint >= 0:
            ip[S.IP_EXT_Q] = int(m.jnt_qposadr[ix.extension_joint])
            ip[S.IP_EXT_V] = int(m.jnt_dofadr[ix.extension_joint])
        ip[S.IP_CYL_ACT] = ix.cylinder_actuator
        ip[S.IP_LIFT_ACT] = ix.lift_actuator
        ip[S.IP_ARM_JNT] = ix.arm_joint
        for key_q, key_v, j in ((S.IP_NUT_Q, S.IP_NUT_V, ix.nut_joint), (S.IP_ARM_Q, S.IP_ARM_V, ix.arm_joint)):
            if j >= 0:
                ip[key_q] = int(m.jnt_qposadr[j])
                ip[key_v] = int(m.jnt_dofadr[j])
        ip[S.IP_PITCH_Q] = int(m.jnt_qposadr[ix.pitch_joint]) if ix.pitch_joint >= 0 else -1
        ip[S.IP_SAMPLE_BODY] = ix.sample_body
        ip[S.IP_LIFT_Q] = int(m.jnt_qposadr[ix.lift_joint]) if ix.lift_joint >= 0 else -1
        ip[S.IP_CTRL_PERIOD] = sim._ctrl_period
        ip[S.IP_TICK] = sim._tick
        ip[S.IP_MAX_ITERS] = SEGMENT_ITERATIONS
        ip[S.IP_HAS_THERMAL] = 1
        ip[S.IP_HAS_CYL] = int(ix.cylinder_actuator >= 0)
        ip[S.IP_HAS_PATCH] = int(ix.sample_body >= 0)
        ip[S.IP_SLIDE_STATE] = int(_S.SLIDE)
        sc, daq = sim.scenario, sim.daq
        s = daq.scaling
        fp[S.FP_DT] = sim.dt_s
        fp[S.FP_NORMAL_V_PER_N] = s.normal_load_v_per_n
        fp[S.FP_FRICTION_V_PER_N] = s.friction_load_v_per_n
        fp[S.FP_POSITION_V_PER_M] = s.position_v_per_m
        fp[S.FP_AI_RANGE] = s.ai_range_v
        fp[S.FP_AO_LOW], fp[S.FP_AO_HIGH] = s.ao_range_v
        fp[S.FP_DAC_LOW], fp[S.FP_DAC_HIGH] = -10.0, 10.0  # quantise_dac's default: the USB-6341 AO range
        fp[S.FP_CELL_K] = float(m.jnt_stiffness[ix.cell_joint]) if ix.cell_joint >= 0 else 0.0
        fp[S.FP_AMBIENT] = sc.test.ambient_temp_c
        fp[S.FP_COF_MIN] = COF_MIN_NORMAL_N
        fp[S.FP_TOL_0:S.FP_TOL_3 + 1] = HOLD_REST_TOLERANCE
        fp[S.FP_SETPOINT] = sim.controller.sequence.params.load_setpoint_n
        lay = sim.scene.layout
        trim = sc.test.steady_window_trim * lay.sliding_distance_m
        fp[S.FP_WINDOW_0], fp[S.FP_WINDOW_1] = lay.origin_x_m + trim, lay.pos1_x_m - trim
        if sim.scenario.scene.fidelity == "fast_forward":
            fp[S.FP_QUIET] = sim.scenario.scene.fast_forward.quiet_speed_m_per_s
        self.cell_n = M.load_cell_params(daq._normal_cell) if daq._normal_cell else np.zeros(M.LOAD_CELL_PARAM_SIZE)
        self.cell_f = M.load_cell_params(daq._friction_cell) if daq._friction_cell else np.zeros(M.LOAD_CELL_PARAM_SIZE)
        self.temps = np.zeros(2)
        self.thermal_c = M.thermal_params(sim.thermal)
        self.pid_s = np.zeros(M.PID_STATE_SIZE)
        self.pneu_s = np.zeros(M.PNEU_STATE_SIZE)
        pneu = self.by_kind.get(S.KIND_PNEUMATIC)
        self.pneu_c = M.pneumatic_params(pneu.chain, pneu.period_s) if pneu else np.zeros(M.PNEU_PARAM_SIZE)
        fric = self.by_kind.get(S.KIND_FRICTION)
        if fric is not None:
            law = fric.law
            self.sav = np.array([law.mu_s, law.mu_max, law.h, law.v_max_m_per_s, law.p0_pa, law.k, law.v_min_m_per_s,
                                 law.p_min_pa, law.c_temp_per_k, law.t_ref_c], float)
            fp[S.FP_DT_OVER_MEMORY] = fric.period_s / fric.memory_length_m if fric.memory_length_m > 0 else 0.0
        else:
            self.sav = np.zeros(10)
        wear = self.by_kind.get(S.KIND_WEAR)
        n = sim.grid.n
        self.wear_p, self.wear_rate, self.wear_dm = np.zeros(n), np.zeros(n), np.zeros(n)
        if wear is not None:
            self.wear_law = np.array(wear.fast_law, float)
            self.abrasive_m = np.ascontiguousarray(wear.regions_m)
            fp[S.FP_TOTAL_AREA] = wear._total_area
        else:
            self.wear_law = np.zeros(7)
            self.abrasive_m = np.zeros((0, 2))
        servo = self.by_kind.get(S.KIND_SERVO)
        if servo is not None:
            fp[S.FP_SERVO_TOL] = servo.tol_m
        lift = self.by_kind.get(S.KIND_LIFT)
        if lift is not None:
            fp[S.FP_LIFT_FORCE] = lift.total_force_n
            fp[S.FP_LIFT_ALPHA] = lift._alpha
        screw = self.by_kind.get(S.KIND_SCREW)
        if screw is not None:
            p = screw.p
            fp[S.FP_SCREW_AE] = p.screw_area_m2 * p.screw_modulus_pa
            fp[S.FP_SCREW_L] = p.screw_length_m
            fp[S.FP_SCREW_START] = p.screw_start_x_m
        scale = self.by_kind.get(S.KIND_SCALE)
        if scale is not None:
            fp[S.FP_PAN_0], fp[S.FP_PAN_1] = scale.pan_x_m
            fp[S.FP_SCALE_PERIOD] = SCALE_LINE_PERIOD_S - 1e-12  # ScaleComponent.update's test
        # log buffers of one segment (the snapshot buffers are sized by set_snapshot_periods)
        self._steps = SEGMENT_ITERATIONS * sim._tick
        self.rows = np.zeros((SEGMENT_ITERATIONS, S.ROW_SIZE))
        self.set_snapshot_periods(1, 1)
        self.ff_dummy = np.zeros(5)
        self._pid_gains = self._pid_p = None
        self._bed_key = self._bed_f = None

    def set_snapshot_periods(self, pose_every: int, patch_every: int) -> None:
        """Size the pose and patch buffers for the run's snapshot periods (physics steps)."""
        m = self.sim.model
        self.ip[S.IP_POSE_EVERY] = pose_every
        self.ip[S.IP_PATCH_EVERY] = patch_every
        n_pose = self._steps // pose_every + 2
        n_patch = self._steps // patch_every + 2
        self.pose_t, self.pose_q = np.zeros(n_pose), np.zeros((n_pose, m.nbody, 7))
        self.patch_t, self.patch_p = np.zeros(n_patch), np.zeros((n_patch, self.sim.grid.n))

    # ------------------------------------------------------------------------------------ exits
    def _exits(self, t: float, t_limit: float) -> tuple | None:
        """The sequence's exit conditions for a segment starting at ``t`` (s): ``(t_exit, band_mode,
        band_centre, band_width, band_flag)``, or None when the next loop may act at once."""
        seq = self.sim.controller.sequence
        s, p, st = seq.state, seq.params, seq.state.state
        times = [t_limit]
        band = (S.BAND_NONE, 0.0, 0.0, 0)
        # "motion complete" with the in-position line held as it is (a change ends the segment):
        # never while low; while high, once the drive was seen moving or the acknowledge time passed
        t_done = math.inf
        if _uses_move_done(st, s.phase) and self.sim.daq.di[ch.DI_DRIVE_IN_POSITION]:
            t_done = -math.inf if s.drive_seen_moving else s.t_cmd_s + p.drive_ack_s
        last_normal = self.sim.controller.last.normal_load_n
        if st is _S.HOME_RAISED:  # lowers the guides once the move is complete and they had their time
            times += [max(t_done, s.t_entry_s + p.guides_move_s), s.t_entry_s + p.move_timeout_s]
        elif st is _S.LOWER_AND_LOAD:
            if s.phase == 0:
                times.append(s.t_phase_s + p.guides_move_s)
            else:
                flag = not math.isnan(s.in_band_since_s)
                if flag:
                    times.append(s.in_band_since_s + p.load_settle_s)
                times.append(s.t_phase_s + p.load_timeout_s)
                band = (S.BAND_INSIDE, p.load_setpoint_n, p.load_tolerance_n, int(flag))
        elif st in (_S.SLIDE, _S.TO_SCALE):
            times += [t_done, s.t_entry_s + p.move_timeout_s]
        elif st is _S.RELEASE_AND_RAISE or (st is _S.STOPPING and s.phase == 0):
            t0 = s.t_entry_s if st is _S.RELEASE_AND_RAISE else s.t_phase_s
            times += [t0 + p.guides_move_s, t0 + p.load_timeout_s]
            band = (S.BAND_BELOW, p.unload_threshold_n, 0.0, int(last_normal < p.unload_threshold_n))
        elif st is _S.WEIGH:  # lines arrive only at Python iterations (the segment ends before them)
            times.append(s.t_phase_s + (p.guides_move_s + p.scale_settle_s if s.phase == 0 else p.scale_timeout_s))
        elif st in (_S.RETURN, _S.STOPPING):
            times += [t_done, s.t_phase_s + (p.guides_move_s if s.phase == 0 else p.move_timeout_s)]
        elif st not in (_S.IDLE, _S.DONE, _S.ESTOP):
            return None
        return (min(times) - EXIT_MARGIN_S,) + band

    def _ff_bookkeeping(self, ff, k: int) -> tuple[int, int]:
        """The fast-forward's mode for the segment's loops and the step at which its ``plan`` must
        run in Python (``(FF_OFF, 0)`` without fast-forward)."""
        if ff is None:
            return S.FF_OFF, 0
        sim, st = self.sim, ff.state
        k_plan = k + sim._tick
        rec = sim.controller.last
        do = sim.daq.do
        do_after = tuple(False if name in _DRIVE_PULSES else v for name, v in do.items())
        regime_after = (rec.state, id(sim.arrays["ref_vel"]), do_after, round(rec.setpoint_n, 9))
        if regime_after != st.regime:
            return S.FF_NOOP, k_plan
        settle_end = st.since_k + ff.settle_steps
        if k_plan < settle_end:
            return S.FF_NOOP, settle_end
        if ff._drive_q < 0:
            return S.FF_HOLD, _NEVER
        ff._cruise()  # fills its cache for this reference
        _ref, start, end, v = ff._cruise_cache
        i0 = int(sim.arrays["ref_i"][0])
        nref = len(sim.arrays["ref_pos"])
        i_plan = min(i0 + (k_plan - k), nref)
        if end >= 0 and v != 0.0 and start <= i_plan <= end:
            flip = k + (end + 1 - i0)
            quiet_until = max(st.relax_until_k, st.cruise_idle_until_k)
            if k_plan < quiet_until:
                return S.FF_NOOP, min(quiet_until, flip)
            if st.window_k < 0:
                return S.FF_NOOP, k_plan
            return S.FF_WINDOW, min(st.window_k + ff.burst_steps, flip)
        flip = k + (start - i0) if (end >= 0 and v != 0.0 and i_plan < start) else _NEVER
        return S.FF_HOLD, flip

    # ------------------------------------------------------------------------------------- run
    def segment(self, k: int, ctrl_next: int, ctrl_last_t: float, next_due: list[int], *, t_limit: float,
                done_grace_s: float, ff, book, rec_log, kernel_args: tuple) -> tuple[int, int, float, int] | None:
        """Run one segment from step ``k`` (a controller loop is due there).

        Parameters
        ----------
        k, ctrl_next : int
            Physics step now and of the next controller loop.
        ctrl_last_t : float
            Time of the last controller loop, s (the PID's loop period is measured from it).
        next_due : list of int
            Next physics step of each component, in the loop's order (updated in place).
        t_limit : float
            Time by which Python must run a loop again, s (the series' limit or the next progress
            report).
        done_grace_s : float
            Time the loop runs on after the sequence reports DONE, s.
        ff : FastForward or None
            The fast-forward fidelity, whose per-loop bookkeeping the segment does.
        book, rec_log : RunBook, SeriesRecorder
            The run book (its sums) and the logs the segment appends to.
        kernel_args : tuple
            The kernel's fixed arguments (``Simulation.run``'s views of mjData and the arrays).

        Returns
        -------
        tuple or None
            ``(k, ctrl_next, ctrl_last_t, reason)`` after the segment (a ``segment.R_*`` code), or
            None when no segment can start here (the readable loop runs this iteration).

        Raises
        ------
        DivergenceError, lft_twin.errors.ParameterError
            The errors the readable loop raises for the same state (a worn-through sample, a bed
            too stiff for the timestep, a pneumatic input out of range).
        """
        sim = self.sim
        daq = sim.daq
        di = daq.di
        if di[ch.DI_STOP] or di[ch.DI_ESTOP] or di[ch.DI_LOOP_END] or daq.edges \
                or daq.serial[ch.SERIAL_SCALE] is not None:
            return None
        dt = sim.dt_s
        t = k * dt
        exits = self._exits(t, t_limit)
        if exits is None:
            return None
        t_exit, band_mode, band_c, band_w, band_flag = exits
        if book.done_t is not None:
            if di[ch.DI_DRIVE_IN_POSITION]:
                return None
            t_exit = min(t_exit, book.done_t + done_grace_s - EXIT_MARGIN_S)
        if t >= t_exit:
            return None
        ff_mode, ff_stop = self._ff_bookkeeping(ff, k)
        seq = sim.controller.sequence
        sst = seq.state
        ip, fp, fs, ist = self.ip, self.fp, self.fs, self.ist
        ip[S.IP_LOAD_ENABLED] = int(sst.state is _S.SLIDE or (sst.state is _S.LOWER_AND_LOAD and sst.phase >= 1))
        ip[S.IP_STATE] = int(sst.state)
        ip[S.IP_RUN_INDEX] = sst.run_index
        ip[S.IP_DI0] = int(bool(di[ch.DI_DRIVE_IN_POSITION]))
        ip[S.IP_BAND_MODE] = band_mode
        ip[S.IP_BAND_FLAG] = band_flag
        ip[S.IP_FF_MODE] = ff_mode
        ip[S.IP_FF_STOP_K] = ff_stop
        fp[S.FP_T_EXIT] = t_exit
        fp[S.FP_BAND_C] = band_c
        fp[S.FP_BAND_W] = band_w
        # ---- state in
        pid = sim.controller.pid
        if pid.state.gains is not self._pid_gains:  # the gains can change between runs (set_gains)
            self._pid_gains, self._pid_p = pid.state.gains, M.pid_params(pid)
        pid_p = self._pid_p
        M.pid_state_into(self.pid_s, pid)
        by = self.by_kind
        pneu = by.get(S.KIND_PNEUMATIC)
        if pneu is not None:
            M.pneumatic_state_into(self.pneu_s, pneu.chain)
        th = sim.thermal.state
        self.temps[0], self.temps[1] = th.layer_c, th.bulk_c
        thc = by.get(S.KIND_THERMAL)
        wear = by.get(S.KIND_WEAR)
        lift = by.get(S.KIND_LIFT)
        servo = by.get(S.KIND_SERVO)
        fric = by.get(S.KIND_FRICTION)
        acc = book._acc
        fs[:] = 0.0
        fs[S.FS_CTRL_LAST_T] = ctrl_last_t
        fs[S.FS_DI] = float(ip[S.IP_DI0])
        fs[S.FS_AO] = daq.ao[ch.AO_REGULATOR]
        fs[S.FS_ACC_COF], fs[S.FS_ACC_ERR2], fs[S.FS_ACC_PITCH] = acc.cof_sum, acc.err2_sum, acc.pitch_sum
        fs[S.FS_ACC_N], fs[S.FS_ACC_PEAK] = acc.n, acc.peak_temp_c
        fs[S.FS_MOVING] = 1.0
        if lift is not None:
            fs[S.FS_LIFT] = lift.state.fraction
            fp[S.FP_LIFT_TARGET] = 1.0 if daq.do[ch.DO_GUIDES_RAISE] else 0.0
        if servo is not None:
            fp[S.FP_SERVO_TARGET] = servo.state.target_m
        if thc is not None:
            fs[S.FS_WIN_J], fs[S.FS_WIN_S_THERMAL] = thc._window_j, thc._window_s
        if wear is not None:
            ws = wear.state
            fs[S.FS_WEAR_RUN], fs[S.FS_WEAR_TOTAL], fs[S.FS_WEAR_SLIDING] = ws.run_loss_mg, ws.total_loss_mg, \
                ws.sliding_distance_m
            fs[S.FS_WIN_SLIDING], fs[S.FS_WIN_S_WEAR] = wear._window_sliding_m, wear._window_s
            bed = wear.bed_arrays()
            if self._bed_key is not bed[5]:  # the unworn bed, taken once
                self._bed_key = bed[5]
                self._bed_f = np.array([bed[1], bed[3], bed[4], bed[7], bed[11], bed[12], bed[13]], float)
            bed_f, k_new, c_new = self._bed_f, bed[5], bed[6]
            ip[S.IP_CHECK_DT] = int(wear._check_dt)
            window_dm = wear._window_dm
        else:
            bed_f, k_new, c_new, window_dm = np.zeros(7), self.wear_p, self.wear_p, self.wear_p
        scale = by.get(S.KIND_SCALE)
        if scale is not None:
            fs[S.FS_SCALE_SINCE] = scale.state.on_pan_since_s
            fp[S.FP_SCALE_LAST_LINE] = scale.state.last_line_s
        sig = ff._last_signature if ff is not None else None
        if sig is not None:
            fs[S.FS_SIG_0:S.FS_SIG_3 + 1] = sig
            fs[S.FS_HAS_SIG] = 1.0
        cn, cf = daq._normal_cell, daq._friction_cell
        noise_n = cn.state.values if cn else self.wear_p
        noise_f = cf.state.values if cf else self.wear_p
        ist[:] = 0
        ist[S.IS_K] = k
        ist[S.IS_CTRL_NEXT] = ctrl_next
        ist[S.IS_NOISE_N] = cn.state.index if cn else 0
        ist[S.IS_NOISE_F] = cf.state.index if cf else 0
        self.next_due[:] = next_due
        a = sim.arrays
        d, m = sim.data, sim.model
        S.run_segment(sim._step1, sim._step2, m._address, d._address, *kernel_args, a["ref_pos"], a["ref_vel"],
                      a["ref_i"], a["work"], d.sensordata, d.xquat, m.jnt_stiffness,
                      ip, fp, fs, ist, self.kinds, self.periods, self.period_s, self.next_due,
                      self.pid_s, pid_p, self.pneu_s, self.pneu_c, self.cell_n, self.cell_f, noise_n, noise_f,
                      self.temps, self.thermal_c, self.sav,
                      fric.state.speed_m_per_s if fric is not None else self.wear_p, self.wear_law, self.abrasive_m,
                      self.wear_p, self.wear_rate, self.wear_dm, window_dm, k_new, c_new, bed_f,
                      ff.state.window_stats if ff is not None else self.ff_dummy,
                      self.rows, self.pose_t, self.pose_q, self.patch_t, self.patch_p)
        # ---- state out
        reason = int(ist[S.IS_REASON])
        n_rows = int(ist[S.IS_ROWS])
        k_end = int(ist[S.IS_K])
        M.pid_state_from(self.pid_s, pid)
        if pneu is not None:
            M.pneumatic_state_from(self.pneu_s, pneu.chain)
        th.layer_c, th.bulk_c = float(self.temps[0]), float(self.temps[1])
        daq.ao[ch.AO_REGULATOR] = float(fs[S.FS_AO])
        di[ch.DI_DRIVE_IN_POSITION] = bool(fs[S.FS_DI])
        acc.cof_sum, acc.err2_sum, acc.pitch_sum = float(fs[S.FS_ACC_COF]), float(fs[S.FS_ACC_ERR2]), \
            float(fs[S.FS_ACC_PITCH])
        acc.n, acc.peak_temp_c = int(fs[S.FS_ACC_N]), float(fs[S.FS_ACC_PEAK])
        if lift is not None:
            lift.state.fraction = float(fs[S.FS_LIFT])
        if servo is not None and fs[S.FS_MOVING] == 0.0:
            servo.state.moving = False
        if thc is not None:
            thc._window_j, thc._window_s = float(fs[S.FS_WIN_J]), float(fs[S.FS_WIN_S_THERMAL])
        if wear is not None:
            ws.run_loss_mg, ws.total_loss_mg = float(fs[S.FS_WEAR_RUN]), float(fs[S.FS_WEAR_TOTAL])
            ws.sliding_distance_m = float(fs[S.FS_WEAR_SLIDING])
            wear._window_sliding_m, wear._window_s = float(fs[S.FS_WIN_SLIDING]), float(fs[S.FS_WIN_S_WEAR])
        if ff is not None and fs[S.FS_HAS_SIG] != 0.0 and ff_mode == S.FF_HOLD:
            ff._last_signature = fs[S.FS_SIG_0:S.FS_SIG_3 + 1].copy()
        if scale is not None:
            scale.state.on_pan_since_s = float(fs[S.FS_SCALE_SINCE])
        if cn:
            cn.state.index = int(ist[S.IS_NOISE_N])
        if cf:
            cf.state.index = int(ist[S.IS_NOISE_F])
        next_due[:] = self.next_due.tolist()
        if n_rows:
            self._after_loops(n_rows)
            rec_log.add_block(self.rows[:n_rows], self.pose_t[:ist[S.IS_POSES]], self.pose_q[:ist[S.IS_POSES]],
                              self.patch_t[:ist[S.IS_PATCHES]], self.patch_p[:ist[S.IS_PATCHES]])
        elif ist[S.IS_POSES] or ist[S.IS_PATCHES]:
            rec_log.add_block(self.rows[:0], self.pose_t[:ist[S.IS_POSES]], self.pose_q[:ist[S.IS_POSES]],
                              self.patch_t[:ist[S.IS_PATCHES]], self.patch_p[:ist[S.IS_PATCHES]])
        if reason == S.R_KERNEL:
            raise sim._diverged(int(ist[S.IS_STATUS]), (k_end + int(a["scal"][SC_FAIL_STEP])) * dt)
        if reason == S.R_PNEUMATIC_INPUT:  # the readable step raises its error for these inputs
            pneu.chain.step(pneu.period_s, daq.ao[ch.AO_REGULATOR], float(d.qpos[pneu._q]), float(d.qvel[pneu._v]))
            raise LftTwinError(f"compiled loop at t = {k_end * dt:.3f} s: the pneumatic mirror refused inputs the "
                               f"readable chain accepts; run with [scene] loop = \"readable\" and report it")
        if reason == S.R_WORN:
            raise wear.worn_through_error(k_end * dt, float(fs[S.FS_WORN_THINNEST]))
        if reason == S.R_BED:
            raise wear.bed_unstable_error(k_end * dt, float(fs[S.FS_WORN_THINNEST]), float(fs[S.FS_WORN_OMEGA]))
        if k_end == k:
            return None
        return k_end, int(ist[S.IS_CTRL_NEXT]), float(fs[S.FS_CTRL_LAST_T]), reason

    def _after_loops(self, n_rows: int) -> None:
        """What the segment's controller loops leave in Main.vi, the sequence and the DAQ."""
        sim = self.sim
        vi, seq, daq, fs = sim.controller, sim.controller.sequence, sim.daq, self.fs
        sst = seq.state
        if _uses_move_done(sst.state, sst.phase) and not self.ip[S.IP_DI0]:
            sst.drive_seen_moving = True
        sst.prev_start = False
        daq.di[ch.DI_START] = False
        for name in _DRIVE_PULSES:
            daq.do[name] = False
        last = vi.last
        vi.last = MainViRecord(t_s=float(fs[S.FS_LAST_T]), normal_load_n=float(fs[S.FS_LAST_NORMAL]),
                               friction_load_n=float(fs[S.FS_LAST_FRICTION]), position_m=float(fs[S.FS_LAST_POSITION]),
                               setpoint_n=float(self.rows[n_rows - 1, 2]), regulator_cmd_v=float(fs[S.FS_LAST_CMD]),
                               state=last.state, run_index=last.run_index, run_in=last.run_in, event=None,
                               scale_mass_g=last.scale_mass_g)
        out = vi.last_outputs
        if out is not None and (out.drive_command is not None or out.event is not None):
            vi.last_outputs = dataclasses.replace(out, drive_command=None, event=None)


