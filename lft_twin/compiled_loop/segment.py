"""One compiled segment of the co-simulation loop: whole loop iterations of
:meth:`lft_twin.sim.Simulation.run` - Main.vi's loop, the plant components at their rates, the
logging, the physics chunk and the fast-forward's bookkeeping - without returning to Python.

An iteration starting at physics step ``k`` does what the readable loop body does, in its order:

1. Main.vi, when its loop is due: the DAQ's analog inputs (load cells with their noise drawn from
   the cells' pre-drawn blocks, amplifier scaling, 16-bit ADC), the sequence's exit conditions, the
   load PID, the regulator command through the DAC, the log row and the run book's sums;
2. every plant component that is due, in the loop's order;
3. the pose and patch snapshots;
4. the physics chunk (:func:`lft_twin.contact.kernel.run_chunk`);
5. the fast-forward's per-loop bookkeeping (window sums, the hold test), when it has one.

The segment ends *before* step 1 of an iteration when the test sequence could act on what the
DAQ reads (a move completes, a timer runs out, the load enters or leaves its band), when the
sample is on the scale, when a noise block is used up or the log buffers are full, and *after*
step 4 when the fast-forward has to decide in Python; Python then runs that iteration (or that
decision) itself. The exit conditions are computed by :mod:`lft_twin.compiled_loop.bridge` from
the sequence's state and are conservative: ending early only costs a Python iteration.
"""
from __future__ import annotations

import math

import numba

from lft_twin.compiled_loop.mirrors import (load_cell_measure, pid_update, pneumatic_force, pneumatic_step,
                                            quantise_adc, quantise_dac, thermal_step)
from lft_twin.constants import ATM_PA
from lft_twin.contact.kernel import SC_FRICTION_POWER, SC_FT, SC_TORQUE, SC_V_SLIP, run_chunk
from lft_twin.laws.fast import (abrasive_pressure_into, mean_of, relax_speed, savkoor_mu_into,
                                semi_empirical_rate_into, wear_apply)

# ---- component kinds, in the loop's order (``kinds`` array)
KIND_SERVO, KIND_DRAG, KIND_SCREW, KIND_LIFT, KIND_PNEUMATIC, KIND_FRICTION, KIND_WEAR, KIND_THERMAL, \
    KIND_SCALE = range(1, 10)

# ---- why a segment ended (``ist[IS_REASON]``)
R_TICKS, R_CONTROLLER, R_FAST_FORWARD, R_NOISE, R_BUFFER, R_SCALE, R_KERNEL, R_PNEUMATIC_INPUT, R_WORN, \
    R_BED = range(10)
REASON_NAMES = ("tick budget", "controller", "fast-forward decision", "noise block used up", "log buffer full",
                "scale line due", "kernel status", "pneumatic input out of range", "worn through",
                "bed too stiff")

# ---- band tests on the normal-load reading (``ip[IP_BAND_MODE]``)
BAND_NONE, BAND_INSIDE, BAND_BELOW = range(3)
# ---- fast-forward bookkeeping (``ip[IP_FF_MODE]``)
FF_OFF, FF_NOOP, FF_WINDOW, FF_HOLD = range(4)

# ---- integer parameters ``ip``
(IP_NORMAL_ADR, IP_CELL_Q, IP_DRIVE_Q, IP_EXT_Q, IP_EXT_V, IP_CYL_ACT, IP_LIFT_ACT, IP_ARM_JNT, IP_NUT_Q, IP_ARM_Q,
 IP_ARM_V, IP_NUT_V, IP_PITCH_Q, IP_SAMPLE_BODY, IP_LIFT_Q, IP_CTRL_PERIOD, IP_TICK, IP_POSE_EVERY, IP_PATCH_EVERY,
 IP_LOAD_ENABLED, IP_STATE, IP_RUN_INDEX, IP_DI0, IP_BAND_MODE, IP_BAND_FLAG, IP_FF_MODE, IP_FF_STOP_K,
 IP_MAX_ITERS, IP_HAS_THERMAL, IP_HAS_CYL, IP_HAS_PATCH, IP_SLIDE_STATE, IP_CHECK_DT) = range(33)
IP_SIZE = 33
# ---- float parameters ``fp``
(FP_DT, FP_T_EXIT, FP_BAND_C, FP_BAND_W, FP_SETPOINT, FP_NORMAL_V_PER_N, FP_FRICTION_V_PER_N, FP_POSITION_V_PER_M,
 FP_AI_RANGE, FP_AO_LOW, FP_AO_HIGH, FP_CELL_K, FP_WINDOW_0, FP_WINDOW_1, FP_SERVO_TARGET, FP_SERVO_TOL,
 FP_LIFT_FORCE, FP_LIFT_ALPHA, FP_LIFT_TARGET, FP_SCREW_AE, FP_SCREW_L, FP_SCREW_START, FP_DT_OVER_MEMORY,
 FP_AMBIENT, FP_PAN_0, FP_PAN_1, FP_QUIET, FP_TOL_0, FP_TOL_1, FP_TOL_2, FP_TOL_3, FP_COF_MIN, FP_TOTAL_AREA,
 FP_DAC_LOW, FP_DAC_HIGH, FP_SCALE_LAST_LINE, FP_SCALE_PERIOD) = range(37)
FP_SIZE = 37
# ---- float state ``fs`` (copied in and out by the bridge)
(FS_CTRL_LAST_T, FS_DI, FS_LIFT, FS_WEAR_RUN, FS_WEAR_TOTAL, FS_WEAR_SLIDING, FS_WIN_SLIDING, FS_WIN_S_WEAR,
 FS_WIN_J, FS_WIN_S_THERMAL, FS_ACC_COF, FS_ACC_ERR2, FS_ACC_PITCH, FS_ACC_N, FS_ACC_PEAK, FS_LAST_T,
 FS_LAST_NORMAL, FS_LAST_FRICTION, FS_LAST_POSITION, FS_LAST_CMD, FS_MOVING, FS_SIG_0, FS_SIG_1, FS_SIG_2,
 FS_SIG_3, FS_HAS_SIG, FS_SCALE_SINCE, FS_AO, FS_WORN_THINNEST, FS_WORN_OMEGA) = range(30)
FS_SIZE = 30
# ---- integer state ``ist``
IS_K, IS_CTRL_NEXT, IS_NOISE_N, IS_NOISE_F, IS_REASON, IS_STATUS, IS_ROWS, IS_POSES, IS_PATCHES, IS_ITERS = range(10)
IST_SIZE = 10
#: Columns of a log row (the order of :data:`lft_twin.run_log.LOG_COLUMNS`).
ROW_SIZE = 14


@numba.njit(cache=True, nogil=True)
def _on_pan(xpos, qpos, ip, fp):  # pragma: no cover - compiled
    x = xpos[ip[IP_SAMPLE_BODY], 0]
    lq = ip[IP_LIFT_Q]
    lowered = lq < 0 or qpos[lq] < 1e-3
    return fp[FP_PAN_0] <= x <= fp[FP_PAN_1] and lowered


@numba.njit(cache=True, nogil=True)
def run_segment(fn_step1, fn_step2, m_ptr, d_ptr,
                qpos, qvel, xpos, xmat, xipos, cvel, subtree_com, act_vel, ctrl, xfrc, biasprm,
                kix, kprm, node_local, wear_depth, node_k, node_c, node_area, mu, regions, out_pressure, out_pen,
                out_speed, scal, drive_state, ref_pos, ref_vel, ref_i, work,
                sensordata, xquat, jnt_stiffness,
                ip, fp, fs, ist, kinds, periods, period_s_of, next_due,
                pid_s, pid_p, pneu_s, pneu_c, cell_n, cell_f, noise_n, noise_f, temps, thermal_c, sav,
                memory_speed, wear_law, abrasive_m, wear_p, wear_rate, wear_dm, window_dm, k_new, c_new, bed,
                ff_stats, rows, pose_t, pose_q, patch_t, patch_p):  # pragma: no cover - compiled
    """Run loop iterations from ``ist[IS_K]`` until an exit condition (module docstring); the
    state arrays are updated in place and ``ist`` says where and why it stopped."""
    dt = fp[FP_DT]
    tick = ip[IP_TICK]
    k = ist[IS_K]
    ctrl_next = ist[IS_CTRL_NEXT]
    in_n = ist[IS_NOISE_N]
    in_f = ist[IS_NOISE_F]
    n_rows = 0
    n_poses = 0
    n_patches = 0
    reason = R_TICKS
    status = 0
    ncomp = kinds.shape[0]
    nbody = xpos.shape[0]
    iters = 0
    for it in range(ip[IP_MAX_ITERS]):
        t = k * dt
        # ---- room in the buffers for one iteration
        if n_rows >= rows.shape[0] or n_poses >= pose_t.shape[0] or n_patches >= patch_t.shape[0]:
            reason = R_BUFFER
            break
        # ---- the scale's RS232 line (a formatted reading with its noise) is made in Python
        for i in range(ncomp):
            if kinds[i] == KIND_SCALE and k >= next_due[i] and _on_pan(xpos, qpos, ip, fp) \
                    and not (t - fp[FP_SCALE_LAST_LINE] < fp[FP_SCALE_PERIOD]):
                reason = R_SCALE
        if reason == R_SCALE:
            break
        # ---- 1. Main.vi
        if k >= ctrl_next:
            if t >= fp[FP_T_EXIT]:
                reason = R_CONTROLLER
                break
            adr = ip[IP_NORMAL_ADR]
            true_normal = -sensordata[adr + 2] if adr >= 0 else 0.0
            cq = ip[IP_CELL_Q]
            true_friction = -fp[FP_CELL_K] * qpos[cq] if cq >= 0 else 0.0
            dq = ip[IP_DRIVE_Q]
            true_position = qpos[dq] if dq >= 0 else 0.0
            zn = 0.0
            zf = 0.0
            use_n = cell_n[2] > 0.0 and adr >= 0
            use_f = cell_f[2] > 0.0 and cq >= 0
            if (use_n and in_n >= noise_n.shape[0]) or (use_f and in_f >= noise_f.shape[0]):
                reason = R_NOISE
                break
            if use_n:
                zn = noise_n[in_n]
            if use_f:
                zf = noise_f[in_f]
            rng_v = fp[FP_AI_RANGE]
            fn_cell = load_cell_measure(cell_n, true_normal, zn) if adr >= 0 else 0.0
            ff_cell = load_cell_measure(cell_f, true_friction, zf) if cq >= 0 else 0.0
            normal_n = quantise_adc(fn_cell * fp[FP_NORMAL_V_PER_N], rng_v) / fp[FP_NORMAL_V_PER_N]
            friction_n = quantise_adc(ff_cell * fp[FP_FRICTION_V_PER_N], rng_v) / fp[FP_FRICTION_V_PER_N]
            position_m = quantise_adc(true_position * fp[FP_POSITION_V_PER_M], rng_v) / fp[FP_POSITION_V_PER_M]
            # the sequence's exit conditions on this loop's readings
            if (fs[FS_DI] != 0.0) != (ip[IP_DI0] != 0):
                reason = R_CONTROLLER
                break
            bm = ip[IP_BAND_MODE]
            if bm == BAND_INSIDE:
                inside = abs(normal_n - fp[FP_BAND_C]) < fp[FP_BAND_W]
                if inside != (ip[IP_BAND_FLAG] != 0):
                    reason = R_CONTROLLER
                    break
            elif bm == BAND_BELOW:
                below = normal_n < fp[FP_BAND_C]
                if below != (ip[IP_BAND_FLAG] != 0):
                    reason = R_CONTROLLER
                    break
            # commit the loop
            if use_n:
                in_n += 1
            if use_f:
                in_f += 1
            dt_loop = t - fs[FS_CTRL_LAST_T]
            if ip[IP_LOAD_ENABLED] != 0:
                setpoint = fp[FP_SETPOINT]
                cmd = pid_update(pid_s, pid_p, setpoint, normal_n, dt_loop)
            else:
                setpoint = 0.0
                pid_update(pid_s, pid_p, 0.0, normal_n, dt_loop)
                cmd = 0.0
            cmd = min(max(cmd, fp[FP_AO_LOW]), fp[FP_AO_HIGH])
            fs[FS_AO] = min(max(quantise_dac(cmd, fp[FP_DAC_LOW], fp[FP_DAC_HIGH]), fp[FP_AO_LOW]), fp[FP_AO_HIGH])
            fs[FS_CTRL_LAST_T] = t
            ctrl_next = k + ip[IP_CTRL_PERIOD]
            cof = friction_n / normal_n if normal_n > fp[FP_COF_MIN] else 0.0
            aq = ip[IP_ARM_Q]
            nq = ip[IP_NUT_Q]
            av = ip[IP_ARM_V]
            nv = ip[IP_NUT_V]
            pq = ip[IP_PITCH_Q]
            r = rows[n_rows]
            r[0] = t
            r[1] = normal_n
            r[2] = setpoint
            r[3] = cmd
            r[4] = pneu_s[3] - ATM_PA if ip[IP_HAS_CYL] != 0 else 0.0
            r[5] = friction_n
            r[6] = cof
            r[7] = (qpos[aq] if aq >= 0 else 0.0) + (qpos[nq] if nq >= 0 else 0.0)
            r[8] = (qvel[av] if av >= 0 else 0.0) + (qvel[nv] if nv >= 0 else 0.0)
            r[9] = scal[SC_TORQUE]
            r[10] = qpos[pq] if pq >= 0 else 0.0
            r[11] = temps[0] if ip[IP_HAS_THERMAL] != 0 else fp[FP_AMBIENT]
            r[12] = ip[IP_STATE]
            r[13] = ip[IP_RUN_INDEX]
            n_rows += 1
            # the run book
            temp_c = temps[0] if ip[IP_HAS_THERMAL] != 0 else math.nan
            if not temp_c <= fs[FS_ACC_PEAK]:
                fs[FS_ACC_PEAK] = temp_c
            if ip[IP_STATE] == ip[IP_SLIDE_STATE] and fp[FP_WINDOW_0] <= position_m <= fp[FP_WINDOW_1]:
                err = normal_n - setpoint
                fs[FS_ACC_COF] += cof
                fs[FS_ACC_ERR2] += err * err
                fs[FS_ACC_PITCH] += qpos[pq] if pq >= 0 else math.nan
                fs[FS_ACC_N] += 1.0
            fs[FS_LAST_T] = t
            fs[FS_LAST_NORMAL] = normal_n
            fs[FS_LAST_FRICTION] = friction_n
            fs[FS_LAST_POSITION] = position_m
            fs[FS_LAST_CMD] = cmd
        # ---- 2. plant components
        for i in range(ncomp):
            if k < next_due[i]:
                continue
            kind = kinds[i]
            period_s = period_s_of[i]
            if kind == KIND_SERVO:
                done = ref_i[0] >= ref_pos.shape[0] - 1
                x = qpos[ip[IP_DRIVE_Q]]
                in_pos = done and abs(x - fp[FP_SERVO_TARGET]) < fp[FP_SERVO_TOL]
                if in_pos:
                    fs[FS_MOVING] = 0.0
                fs[FS_DI] = 1.0 if in_pos else 0.0
            elif kind == KIND_SCREW:
                big_l = fp[FP_SCREW_L]
                a = min(max(qpos[ip[IP_NUT_Q]] - fp[FP_SCREW_START], 0.01 * big_l), 0.99 * big_l)
                jnt_stiffness[ip[IP_ARM_JNT]] = fp[FP_SCREW_AE] * big_l / (a * (big_l - a))
            elif kind == KIND_LIFT:
                fs[FS_LIFT] += fp[FP_LIFT_ALPHA] * (fp[FP_LIFT_TARGET] - fs[FS_LIFT])
                ctrl[ip[IP_LIFT_ACT]] = fp[FP_LIFT_FORCE] * fs[FS_LIFT]
            elif kind == KIND_PNEUMATIC:
                if not pneumatic_step(pneu_s, pneu_c, period_s, fs[FS_AO], qpos[ip[IP_EXT_Q]], qvel[ip[IP_EXT_V]]):
                    reason = R_PNEUMATIC_INPUT
                    break
                ctrl[ip[IP_CYL_ACT]] = pneumatic_force(pneu_s, pneu_c)
            elif kind == KIND_FRICTION:
                if fp[FP_DT_OVER_MEMORY] > 0.0:
                    relax_speed(memory_speed, out_speed, fp[FP_DT_OVER_MEMORY])
                    v = memory_speed
                else:
                    v = out_speed
                savkoor_mu_into(mu, v, out_pressure, temps[0], sav[0], sav[1], sav[2], sav[3], sav[4], sav[5],
                                sav[6], sav[7], sav[8], sav[9])
            elif kind == KIND_WEAR:
                pressed = abrasive_pressure_into(wear_p, out_pressure, node_local[:, 0], xpos[ip[IP_SAMPLE_BODY], 0],
                                                 abrasive_m)
                semi_empirical_rate_into(wear_rate, wear_p, out_speed, node_area, fp[FP_TOTAL_AREA], wear_law[0],
                                         wear_law[1], wear_law[2], wear_law[3], wear_law[4], wear_law[5], wear_law[6])
                sliding = mean_of(out_speed) * period_s if pressed else 0.0
                for j in range(wear_rate.shape[0]):
                    wear_dm[j] = wear_rate[j] * period_s
                loss, thinnest, omega = wear_apply(wear_dm, wear_depth, bed[0], node_area, bed[1], bed[2], k_new,
                                                   c_new, bed[3], node_k, node_c, kprm, int(bed[4]), bed[5], bed[6])
                if thinnest < bed[2]:
                    fs[FS_WORN_THINNEST] = thinnest
                    reason = R_WORN
                    break
                if ip[IP_CHECK_DT] != 0 and omega * dt > 2.0:
                    fs[FS_WORN_THINNEST] = thinnest
                    fs[FS_WORN_OMEGA] = omega
                    reason = R_BED
                    break
                fs[FS_WEAR_RUN] += loss
                fs[FS_WEAR_TOTAL] += loss
                fs[FS_WEAR_SLIDING] += sliding
                for j in range(wear_rate.shape[0]):
                    window_dm[j] += wear_rate[j] * period_s
                fs[FS_WIN_SLIDING] += sliding
                fs[FS_WIN_S_WEAR] += period_s
            elif kind == KIND_THERMAL:
                power = scal[SC_FRICTION_POWER]
                thermal_step(temps, thermal_c, power)
                fs[FS_WIN_J] += power * period_s
                fs[FS_WIN_S_THERMAL] += period_s
            elif kind == KIND_SCALE:  # no line due (that ended the segment above): the pan timer
                if _on_pan(xpos, qpos, ip, fp):
                    if fs[FS_SCALE_SINCE] < 0.0:
                        fs[FS_SCALE_SINCE] = t
                else:
                    fs[FS_SCALE_SINCE] = -1.0
            next_due[i] = k + periods[i]
        if reason != R_TICKS:
            break
        # ---- 3. snapshots
        if k % ip[IP_POSE_EVERY] == 0:
            pose_t[n_poses] = t
            for b in range(nbody):
                for c in range(3):
                    pose_q[n_poses, b, c] = xpos[b, c]
                for c in range(4):
                    pose_q[n_poses, b, 3 + c] = xquat[b, c]
            n_poses += 1
        if ip[IP_HAS_PATCH] != 0 and k % ip[IP_PATCH_EVERY] == 0:
            patch_t[n_patches] = t
            for j in range(out_pressure.shape[0]):
                patch_p[n_patches, j] = out_pressure[j]
            n_patches += 1
        # ---- 4. physics
        status = run_chunk(fn_step1, fn_step2, m_ptr, d_ptr, tick, qpos, qvel, xpos, xmat, xipos, cvel, subtree_com,
                           act_vel, ctrl, xfrc, biasprm, kix, kprm, node_local, wear_depth, node_k, node_c, node_area,
                           mu, regions, out_pressure, out_pen, out_speed, scal, drive_state, ref_pos, ref_vel, ref_i,
                           work)
        iters += 1
        if status != 0:
            reason = R_KERNEL
            break
        k += tick
        # ---- 5. the fast-forward's bookkeeping at this loop (its plan() in Python at the stop step)
        mode = ip[IP_FF_MODE]
        if mode != FF_OFF and k >= ctrl_next:
            if k >= ip[IP_FF_STOP_K]:
                reason = R_FAST_FORWARD
                break
            if mode == FF_WINDOW:
                vs = scal[SC_V_SLIP]
                f = scal[SC_FT]
                ff_stats[0] += 1.0
                ff_stats[1] += vs
                ff_stats[2] += vs * vs
                ff_stats[3] += f
                ff_stats[4] += f * f
            elif mode == FF_HOLD:
                s0 = fs[FS_AO]
                s1 = pneu_s[1]
                s2 = pneu_s[3]
                s3 = fs[FS_LIFT]
                moving = ip[IP_DRIVE_Q] >= 0 and ref_i[0] < ref_pos.shape[0] - 1
                quiet = True
                for j in range(qvel.shape[0]):
                    if abs(qvel[j]) > fp[FP_QUIET]:
                        quiet = False
                would_jump = (not moving) and quiet and fs[FS_HAS_SIG] != 0.0 \
                    and abs(s0 - fs[FS_SIG_0]) <= fp[FP_TOL_0] and abs(s1 - fs[FS_SIG_1]) <= fp[FP_TOL_1] \
                    and abs(s2 - fs[FS_SIG_2]) <= fp[FP_TOL_2] and abs(s3 - fs[FS_SIG_3]) <= fp[FP_TOL_3]
                if would_jump:  # plan() jumps here: leave it the signature it will compare with
                    reason = R_FAST_FORWARD
                    break
                fs[FS_SIG_0] = s0
                fs[FS_SIG_1] = s1
                fs[FS_SIG_2] = s2
                fs[FS_SIG_3] = s3
                fs[FS_HAS_SIG] = 1.0
    ist[IS_K] = k
    ist[IS_CTRL_NEXT] = ctrl_next
    ist[IS_NOISE_N] = in_n
    ist[IS_NOISE_F] = in_f
    ist[IS_REASON] = reason
    ist[IS_STATUS] = status
    ist[IS_ROWS] = n_rows
    ist[IS_POSES] = n_poses
    ist[IS_PATCHES] = n_patches
    ist[IS_ITERS] = iters
