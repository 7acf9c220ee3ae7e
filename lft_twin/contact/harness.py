"""Run the compiled contact kernel on any model that has a sample body and a friction actuator.

The full twin (:class:`lft_twin.sim.Simulation`) builds these arrays from a scenario; this harness
does the same for small purpose-built models (tests, convergence and stability studies), without
the drive, the controller or the plant components.
"""
from __future__ import annotations

import mujoco
import numpy as np

from lft_twin.constants import GRAVITY_M_PER_S2
from lft_twin.contact import kernel as K
from lft_twin.contact.mjcall import step_function_addresses
from lft_twin.contact.patch import NodeGrid


class PatchHarness:
    """Kernel arrays for ``model`` with the node bed on ``sample_body``.

    Parameters
    ----------
    model, data : MuJoCo model and data.
    sample_body : int
        Body carrying the nodes.
    friction_actuator : int
        Affine-damper site actuator at the contact plane (see :mod:`lft_twin.contact.kernel`).
    grid : NodeGrid
    k_n_per_m, c_n_s_per_m : ndarray, shape (N,)
        Node stiffness and damping.
    regions : sequence of (x0_m, x1_m, z_m)
    mu : float or ndarray
        Friction coefficient of every node (held; a Coulomb law).
    v_reg_m_per_s : float
        Friction regularisation speed.
    """

    def __init__(self, model, data, *, sample_body: int, friction_actuator: int, grid: NodeGrid, k_n_per_m,
                 c_n_s_per_m, regions, mu, v_reg_m_per_s: float = 1e-3, max_penetration_m: float = 0.01,
                 max_pressure_pa: float = 1e9, max_speed: float = 100.0):
        self.model, self.data = model, data
        n = grid.n
        ix = np.zeros(K.IX_SIZE, np.int64)
        ix[K.IX_SAMPLE_BODY] = sample_body
        ix[K.IX_SAMPLE_ROOT] = model.body_rootid[sample_body]
        ix[K.IX_FRICTION_ACT] = friction_actuator
        ix[K.IX_HAS_PATCH] = 1
        ix[K.IX_WATCH_NDOF] = model.nv
        prm = np.zeros(K.PR_SIZE)
        prm[K.PR_V_REG] = v_reg_m_per_s
        prm[K.PR_MAX_PEN] = max_penetration_m
        prm[K.PR_MAX_PRESSURE] = max_pressure_pa
        prm[K.PR_MAX_SPEED] = max_speed
        prm[K.PR_DT] = model.opt.timestep
        self.a = {
            "ix": ix, "prm": prm, "node_local": np.ascontiguousarray(grid.local_m), "wear_depth": np.zeros(n),
            "node_k": np.ascontiguousarray(k_n_per_m, float), "node_c": np.ascontiguousarray(c_n_s_per_m, float),
            "node_area": grid.area_m2.copy(), "mu": np.broadcast_to(np.asarray(mu, float), (n,)).copy(),
            "regions": np.asarray(regions, float).reshape(-1, 3), "out_pressure": np.zeros(n), "out_pen": np.zeros(n),
            "out_speed": np.zeros(n), "scal": np.zeros(K.SC_SIZE), "drive_state": np.zeros(2), "ref_pos": np.zeros(1),
            "ref_vel": np.zeros(1), "ref_i": np.zeros(1, np.int64), "work": np.zeros((K.WK_SIZE, n)),
        }
        self._fn = step_function_addresses()

    def step(self, n: int = 1) -> int:
        """Advance ``n`` physics steps; returns the kernel's status code (0 = ok)."""
        m, d, a = self.model, self.data, self.a
        return K.run_chunk(self._fn[0], self._fn[1], m._address, d._address, n, d.qpos, d.qvel, d.xpos, d.xmat,
                           d.xipos, d.cvel, d.subtree_com, d.actuator_velocity, d.ctrl, d.xfrc_applied,
                           m.actuator_biasprm, a["ix"], a["prm"], a["node_local"], a["wear_depth"], a["node_k"],
                           a["node_c"], a["node_area"], a["mu"], a["regions"], a["out_pressure"], a["out_pen"],
                           a["out_speed"], a["scal"], a["drive_state"], a["ref_pos"], a["ref_vel"], a["ref_i"],
                           a["work"])

    @property
    def normal_force_n(self) -> float:
        """Normal resultant of the last step, N."""
        return float(self.a["scal"][K.SC_FN])

    @property
    def friction_force_n(self) -> float:
        """Friction force the actuator applied in the last step, N (signed, along the site's x)."""
        return float(self.data.actuator_force[int(self.a["ix"][K.IX_FRICTION_ACT])])


def block_on_bed_model(*, length_m: float, width_m: float, thickness_m: float, hinge_at_contact: bool, drive: str,
                       mass_carrier_kg: float = 1.0, mass_block_kg: float = 0.5, dt_s: float = 5e-4):
    """A rigid block on the node bed, for closed-form checks of the contact patch.

    A carrier on slides x and z holds the block on a pitch hinge (at the block's bottom face when
    ``hinge_at_contact``, else at its centre); the friction damper actuator (index 0) sits at the
    contact plane. ``drive = "velocity"``: x follows ``ctrl[1]`` through a stiff implicit velocity
    servo; ``drive = "torque"``: ``ctrl[1]`` is a torque on the pitch hinge, N m. The block's
    bottom face starts 10 um below z = 0 (resting on the bed). Body 2 is the block.

    Returns
    -------
    (mujoco.MjModel, mujoco.MjData)
    """
    L, W, T = length_m, width_m, thickness_m
    s = mujoco.MjSpec()
    s.option.timestep = dt_s
    s.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    s.option.gravity = [0.0, 0.0, -GRAVITY_M_PER_S2]
    s.option.disableflags = int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    c = s.worldbody.add_body(name="carrier", pos=[0, 0, T / 2 + 0.02])
    for name, axis in (("x", [1, 0, 0]), ("z", [0, 0, 1])):
        c.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
    g = c.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.01], mass=mass_carrier_kg)
    g.contype = g.conaffinity = 0
    b = c.add_body(name="block", pos=[0, 0, -0.02])
    b.add_joint(name="pitch", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0],
                pos=[0, 0, -T / 2 if hinge_at_contact else 0.0])
    g = b.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[L / 2, W / 2, T / 2], mass=mass_block_kg)
    g.contype = g.conaffinity = 0
    b.add_site(name="contact", pos=[0, 0, -T / 2])
    a = s.add_actuator(name="friction", target="contact", trntype=mujoco.mjtTrn.mjTRN_SITE, gear=[1, 0, 0, 0, 0, 0])
    a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    a.gainprm[0] = 0.0
    if drive == "velocity":
        kv = 5000.0  # N s/m: the servo holds the commanded speed (implicit under implicitfast)
        v = s.add_actuator(name="servo", target="x", trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0])
        v.gainprm[0] = kv
        v.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        v.biasprm[2] = -kv
    elif drive == "torque":
        s.add_actuator(name="torque", target="pitch", trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0])
    else:
        raise ValueError(f"drive must be 'velocity' or 'torque', not {drive!r}")
    m = s.compile()
    d = mujoco.MjData(m)
    d.qpos[1] = -1e-5
    mujoco.mj_forward(m, d)
    return m, d
