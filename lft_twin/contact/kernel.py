"""The compiled inner loop: ``mj_step1`` -> contact patch and servo drive -> ``mj_step2``, n times.

Everything that must run at the physics rate is here, in numba, so the Python co-simulation loop
runs only at the slower component rates (NOTES: a Python-per-step numpy patch costs 25x bare
stepping). The readable reference of the patch maths is :func:`lft_twin.contact.patch.patch_forces`;
``tests/test_patch.py`` holds this kernel to it.

Patch (node bed, chapter 5's node-based contact): each node i of the sample's bottom face sits at
``node_local[i] + (0, 0, wear_depth[i])`` in the sample frame; its penetration into the surface
below it is ``delta = z_surface(x) - z_node``; its normal force is ``f = max(0, k_i delta + c_i ddelta/dt)``
(no tension); its friction is ``mu_i f`` with ``mu_i`` held from the last friction-law update. The
normal resultant and its moment go to ``xfrc_applied`` of the sample body. The friction resultant
acts at the contact site, along the surface's x axis (the actuator's gear is read in the world-fixed
``surface_frame`` site, :func:`lft_twin.scene.compose_scene`, not in the pitched sample's frame),
through an affine-damper actuator whose damping is set each step to
``sum(mu f) / max(|v|, v_reg)``: MuJoCo's implicitfast integrator then treats the friction's velocity
dependence implicitly, so it cannot chatter at start, stop or reversal (NOTES), and below ``v_reg``
the friction is viscous (the explicit v -> 0 limit).

Status codes returned: 0 ok; 1 non-finite state; 2 penetration above its bound; 3 speed above its
bound; 4 node pressure above its bound. ``scal[SC_FAIL_STEP]`` holds the step at which it stopped.
"""
from __future__ import annotations

import math

import numba

from lft_twin.contact.mjcall import call_model_data
from lft_twin.plant.servo_drive import drive_torque_nm

# Layout of the integer index array ``ix``.
IX_SAMPLE_BODY, IX_SAMPLE_ROOT, IX_FRICTION_ACT, IX_SERVO_ACT, IX_DRIVE_QPOS, IX_DRIVE_DOF, IX_HAS_PATCH, \
    IX_HAS_DRIVE, IX_WATCH_DOF0, IX_WATCH_NDOF = range(10)
IX_SIZE = 10
# Layout of the float parameter array ``prm``.
PR_V_REG, PR_MAX_PEN, PR_MAX_SPEED, PR_MAX_PRESSURE, PR_KPP, PR_KVP, PR_KVI, PR_VFF, PR_TORQUE_LIMIT, PR_LEAD, \
    PR_ENC_RES, PR_DT, PR_MOTOR_SPEED_LIMIT = range(13)
PR_SIZE = 13
# Layout of the float output array ``scal`` (values of the last step of the chunk).
SC_FN, SC_FT, SC_MAX_PEN, SC_V_SLIP, SC_TORQUE, SC_FAIL_STEP, SC_N_CONTACT, SC_FRICTION_POWER = range(8)
SC_SIZE = 8
# Rows of the scratch array ``work`` (shape (WK_SIZE, n_nodes)): node x, y, z (world), and the
# surface height under the node, then its bed force.
WK_X, WK_Y, WK_Z, WK_F = range(4)
WK_SIZE = 4


# error_model "numpy": no zero-division check per division (every divisor here is a node area,
# the regularisation speed or the encoder resolution, all checked positive at build), so the node
# loops vectorise; fastmath off: the same IEEE operations as the readable patch maths.
@numba.njit(cache=True, fastmath=False, error_model="numpy")
def run_chunk(fn_step1, fn_step2, m_ptr, d_ptr, n_steps,
              qpos, qvel, xpos, xmat, xipos, cvel, subtree_com, act_vel, ctrl, xfrc, biasprm,
              ix, prm,
              node_local, wear_depth, node_k, node_c, node_area, mu, regions,
              out_pressure, out_pen, out_speed, scal,
              drive_state, ref_pos, ref_vel, ref_i, work):
    """Advance the model ``n_steps`` physics steps (see module docstring). Returns a status code.
    ``work``: scratch, shape ``(WK_SIZE, n_nodes)``."""
    b = ix[IX_SAMPLE_BODY]
    root = ix[IX_SAMPLE_ROOT]
    fa = ix[IX_FRICTION_ACT]
    n_nodes = node_local.shape[0]
    n_reg = regions.shape[0]
    for step in range(n_steps):
        call_model_data(fn_step1, m_ptr, d_ptr)
        if ix[IX_HAS_PATCH] != 0:
            # Sample pose and velocity (cvel: [rot; lin] about the root's subtree com).
            px = xpos[b, 0]
            py = xpos[b, 1]
            pz = xpos[b, 2]
            wx = cvel[b, 0]
            wy = cvel[b, 1]
            wz = cvel[b, 2]
            vx0 = cvel[b, 3]
            vy0 = cvel[b, 4]
            vz0 = cvel[b, 5]
            cx = subtree_com[root, 0]
            cy = subtree_com[root, 1]
            cz = subtree_com[root, 2]
            fz_sum = 0.0
            tx = 0.0
            ty = 0.0
            tz = 0.0
            ft_sum = 0.0
            max_pen = -1.0
            n_contact = 0
            # the body's frame and com in locals: the compiler cannot hoist these loads out of the
            # node loops itself (the output arrays might alias them); same arithmetic either way
            r00 = xmat[b, 0]
            r01 = xmat[b, 1]
            r02 = xmat[b, 2]
            r10 = xmat[b, 3]
            r11 = xmat[b, 4]
            r12 = xmat[b, 5]
            r20 = xmat[b, 6]
            r21 = xmat[b, 7]
            r22 = xmat[b, 8]
            comx = xipos[b, 0]
            comy = xipos[b, 1]
            max_pressure = prm[PR_MAX_PRESSURE]
            wx_n = work[WK_X]
            wy_n = work[WK_Y]
            wz_n = work[WK_Z]
            f_n = work[WK_F]
            # pass 1, node by node with no dependence between nodes (the compiler vectorises it):
            # world position, the surface under the node (first region that holds it), penetration,
            # node speed, bed force
            for i in range(n_nodes):
                lx = node_local[i, 0]
                ly = node_local[i, 1]
                lz = node_local[i, 2] + wear_depth[i]
                wx_n[i] = px + r00 * lx + r01 * ly + r02 * lz
                wy_n[i] = py + r10 * lx + r11 * ly + r12 * lz
                wz_n[i] = pz + r20 * lx + r21 * ly + r22 * lz
            for i in range(n_nodes):
                f_n[i] = -1.0e9  # surface height under the node
            for r in range(n_reg - 1, -1, -1):  # backwards: the first region holding the node wins
                x0 = regions[r, 0]
                x1 = regions[r, 1]
                z = regions[r, 2]
                for i in range(n_nodes):
                    f_n[i] = z if x0 <= wx_n[i] <= x1 else f_n[i]
            for i in range(n_nodes):
                wzp = wz_n[i]
                pen = f_n[i] - wzp
                rx = wx_n[i] - cx
                ry = wy_n[i] - cy
                rz = wzp - cz
                nvx = vx0 + wy * rz - wz * ry
                nvy = vy0 + wz * rx - wx * rz
                nvz = vz0 + wx * ry - wy * rx
                f = node_k[i] * pen - node_c[i] * nvz
                f = (0.0 if f < 0.0 else f) if pen > 0.0 else 0.0
                out_pen[i] = pen
                out_pressure[i] = f / node_area[i]
                out_speed[i] = math.sqrt(nvx * nvx + nvy * nvy)
                f_n[i] = f
            # pass 2, in node order: the resultants (sums in the same order as one pass would make)
            for i in range(n_nodes):
                pen = out_pen[i]
                f = f_n[i]
                if pen > 0.0:
                    n_contact += 1
                if pen > max_pen:
                    max_pen = pen
                if f > 0.0:
                    fz_sum += f
                    # moment of (0, 0, f) at the node about the body's com
                    ax = wx_n[i] - comx
                    ay = wy_n[i] - comy
                    tx += ay * f
                    ty -= ax * f
                    ft_sum += mu[i] * f
                    if out_pressure[i] > max_pressure:
                        scal[SC_FAIL_STEP] = step
                        return 4
            xfrc[b, 0] = 0.0
            xfrc[b, 1] = 0.0
            xfrc[b, 2] = fz_sum
            xfrc[b, 3] = tx
            xfrc[b, 4] = ty
            xfrc[b, 5] = tz
            v = act_vel[fa]
            av = abs(v)
            vreg = prm[PR_V_REG]
            biasprm[fa, 2] = -ft_sum / (av if av > vreg else vreg)
            scal[SC_FN] = fz_sum
            scal[SC_FT] = ft_sum
            scal[SC_MAX_PEN] = max_pen
            scal[SC_V_SLIP] = v
            scal[SC_N_CONTACT] = n_contact
            scal[SC_FRICTION_POWER] = ft_sum * av if av > vreg else ft_sum * av * av / vreg
            if max_pen > prm[PR_MAX_PEN]:
                scal[SC_FAIL_STEP] = step
                return 2
        if ix[IX_HAS_DRIVE] != 0:
            k = ref_i[0]
            nref = ref_pos.shape[0]
            if k >= nref:
                k = nref - 1
            else:
                ref_i[0] = k + 1
            res = prm[PR_ENC_RES]
            x_meas = math.floor(qpos[ix[IX_DRIVE_QPOS]] / res + 0.5) * res
            tq = drive_torque_nm(drive_state, x_meas, qvel[ix[IX_DRIVE_DOF]], ref_pos[k], ref_vel[k], prm[PR_DT],
                                 prm[PR_KPP], prm[PR_KVP], prm[PR_KVI], prm[PR_VFF], prm[PR_TORQUE_LIMIT], prm[PR_LEAD],
                                 prm[PR_MOTOR_SPEED_LIMIT])
            ctrl[ix[IX_SERVO_ACT]] = tq
            scal[SC_TORQUE] = tq
        call_model_data(fn_step2, m_ptr, d_ptr)
        # stability guard: every step, on the watched dofs
        d0 = ix[IX_WATCH_DOF0]
        for j in range(d0, d0 + ix[IX_WATCH_NDOF]):
            if not (math.isfinite(qvel[j])):
                scal[SC_FAIL_STEP] = step
                return 1
            if abs(qvel[j]) > prm[PR_MAX_SPEED]:
                scal[SC_FAIL_STEP] = step
                return 3
    return 0
