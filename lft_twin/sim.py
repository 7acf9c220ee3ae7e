"""The co-simulation: a composed scene, the rig's own controller, plant components at their rates
around a compiled physics-rate kernel, and the bookkeeping of runs.

Build once (:class:`Simulation`), then :meth:`Simulation.run`. Timing: the physics step ``dt`` is the
scene's timestep; every component runs every ``period / dt`` steps (a whole number, checked at build,
as dm_control's composer does); the loop advances the kernel by the greatest common divisor of the
periods between component updates. Same scenario and seed, same numbers, bit for bit: every random
stream is a child of the scenario's seed, and nothing reads the wall clock except the reports.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from lft_twin.compiled_loop.bridge import CompiledLoop
from lft_twin.components import (CarriageDragComponent, FrictionLawComponent, PlantContext, PneumaticComponent,
                                 ScaleComponent, ScrewStiffnessComponent, ServoDriveComponent, ThermalComponent,
                                 TrackLiftComponent, WearComponent)
from lft_twin.contact import kernel as K
from lft_twin.compiled_loop.segment import R_FAST_FORWARD as SEGMENT_FF_PENDING
from lft_twin.contact.mjcall import step_function_addresses
from lft_twin.contact.patch import PatchParams, bed_coefficients, make_grid
from lft_twin.controllers.daq import DaqScaling
from lft_twin.controllers.labview_pid import LabviewPid, PidParams
from lft_twin.controllers.load_steps import LoadStepProgram
from lft_twin.controllers.main_vi import MainVi
from lft_twin.controllers.sequence import SequenceParams, TestSequence
from lft_twin.daq_adapter import SimDaq
from lft_twin.errors import LftTwinError
from lft_twin.fast_forward import FastForward
from lft_twin.laws.friction import make_friction_law
from lft_twin.laws.wear import make_wear_law
from lft_twin.material import load_material
from lft_twin.plant.pneumatics import PneumaticChain
from lft_twin.plant.sensors import FRICTION_CELL, NORMAL_CELL, LoadCell, Scale, ScaleParams
from lft_twin.plant.servo_drive import ServoParams
from lft_twin.plant.thermal import SampleThermal, ThermalParams
from lft_twin.records import PatchLog, PoseLog, RunSummary, SeriesLog
from lft_twin.run_log import RunBook, SeriesRecorder, cof_of
from lft_twin.scene import Scene, SceneExtras, compose_scene
from lft_twin.stability import (DivergenceError, Mode, coupled_modes, divergence_message, dof_inertia, remedy,
                                stiffest)

#: Operator action: the green button is pressed at this time and held this long, s (assumed).
START_PRESS_S = (0.01, 0.05)
#: Time the loop keeps running after the sequence reports DONE (carriage homing), s.
DONE_GRACE_S = 30.0
#: Kinetic-energy bound, J: far above anything the rig can store (109 kg reflected at 2.1 m/s is 240 J).
MAX_KINETIC_ENERGY_J = 5.0e3
#: Speed bound for every dof, m/s or rad/s (the drive limit is 2.08 m/s).
MAX_DOF_SPEED = 50.0


class BuildError(LftTwinError):
    """A simulation cannot be built from the scenario (for example a component without its part)."""


def _period_steps(name: str, rate_hz: float, dt_s: float) -> int:
    ratio = 1.0 / (rate_hz * dt_s)
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        lo = 1.0 / (max(n, 1) * dt_s)
        hi = 1.0 / ((n + 1) * dt_s)
        raise BuildError(f"{name} rate {rate_hz:g} Hz is not a whole multiple of the physics step {dt_s:g} s; "
                         f"nearest valid rates: {hi:g} Hz or {lo:g} Hz")
    return n


@dataclass
class SimulationResult:
    """What a run series produced.

    Attributes
    ----------
    series : SeriesLog
        Signals at the DAQ rate.
    poses : PoseLog
        Body poses for the 3D view.
    patch : PatchLog
        Patch pressure snapshots and wear profiles.
    runs : list of RunSummary
        One row per run.
    sim_time_s, wall_time_s : float
        Simulated and wall-clock time, s.
    steps : int
        Physics steps the simulated time spans (integrated plus jumped).
    stop_reason : str
        Why the series ended.
    jumped_steps : int
        Of ``steps``, those the fast-forward fidelity jumped over instead of integrating (0 at
        full fidelity).
    n_jumps : int
        Number of fast-forward jumps.
    compiled_steps : int
        Of the integrated steps, those run inside compiled segments (:mod:`lft_twin.compiled_loop`;
        0 with ``[scene] loop = "readable"`` or where the scene has no compiled mirror).
    """

    series: SeriesLog
    poses: PoseLog
    patch: PatchLog | None
    runs: list[RunSummary]
    sim_time_s: float
    wall_time_s: float
    steps: int
    stop_reason: str = ""
    jumped_steps: int = 0
    n_jumps: int = 0
    compiled_steps: int = 0

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf


class Simulation:
    """A built twin for one scenario.

    Parameters
    ----------
    scenario : lft_twin.scenario.Scenario
        Resolved scenario.
    check_timestep : bool
        Refuse a timestep above the explicit stability limit 2 / omega of the scene's stiffest
        mode (default). ``False`` lets the run start, and the stability guard stops it when it
        diverges (for stability studies).
    """

    def __init__(self, scenario, *, check_timestep: bool = True):
        self.scenario = sc = scenario
        dt = sc.scene.timestep_s
        self.dt_s = dt
        self.material = load_material(sc.sample.compound)
        sample_params = sc.sample.params()
        self.sample_params = sample_params
        self.servo_params = ServoParams()
        self.pneumatic = PneumaticChain(sc.pneumatics)
        cyl = self.pneumatic.params.cylinder
        part_params = dict(sc.scene.part_params)
        part_params["sample"] = sample_params
        extras = SceneExtras(
            rotor_inertia_kg_m2=self.servo_params.rotor_inertia_kg_m2, lead_m=self.servo_params.lead_m,
            belt_ratio=self.servo_params.belt_ratio, peak_torque_nm=self.servo_params.peak_torque_nm,
            friction_cell_stiffness_n_per_m=FRICTION_CELL.stiffness_n_per_m,
            seal_friction_n=cyl.seal_coulomb_n, seal_damping_n_s_per_m=cyl.seal_viscous_n_s_per_m,
            sample_density_kg_m3=self.material.density_kg_m3)
        self.scene: Scene = compose_scene(sc.scene.parts, extras=extras, params=part_params, timestep_s=dt,
                                          source=sc.source)
        self.model = m = self.scene.model
        self.data = d = mujoco.MjData(m)
        self._scratch = mujoco.MjData(m)  # for mj_setConst (it overwrites the data it is given)
        ix = self.scene.index
        seeds = np.random.SeedSequence(sc.seed).spawn(5)
        self._rng = {k: np.random.default_rng(s) for k, s in zip(("normal", "friction", "scale", "jitter", "spare"), seeds)}
        self._init_state()
        self.patch_params = PatchParams(nx=sc.contact.nx, ny=sc.contact.ny,
                                        friction_v_reg_m_per_s=sc.contact.friction_v_reg_m_per_s)
        self.arrays = self._kernel_arrays()
        # Drive gains: the drive's inertia ratio as its auto-tuning (P1-37) would estimate it.
        if ix.arm_joint >= 0:
            drive_joint = ix.nut_joint if ix.nut_joint >= 0 else ix.arm_joint
            lin_mass = dof_inertia(m, int(m.jnt_dofadr[drive_joint]))
            if ix.nut_joint >= 0:
                lin_mass = float(m.body_subtreemass[m.jnt_bodyid[ix.nut_joint]]) + float(m.dof_armature[m.jnt_dofadr[drive_joint]])
            j_sys = lin_mass * (self.servo_params.lead_m / (2 * math.pi)) ** 2
            self.servo_params = dataclasses.replace(
                self.servo_params, inertia_ratio=j_sys / self.servo_params.rotor_inertia_kg_m2 - 1.0)
        self._fill_kernel_params()
        self.modes = self._modes()
        top = stiffest(self.modes)
        if check_timestep and top is not None and dt > top.max_stable_dt_s:
            raise BuildError(f"{sc.source}: [scene] timestep = {dt:g} s is above the stability limit of the "
                             f"scene's stiffest mode ({top.name}, {top.omega_rad_s / (2 * math.pi):.0f} Hz): "
                             f"allowed timestep <= {top.max_stable_dt_s:.3g} s; reduce timestep_ms "
                             f"{remedy(top.name)}")
        self.daq = self._make_daq()
        self.ctx = PlantContext(m, d, self.scene, self.daq, dt, self.arrays)  # what the components share
        self.controller = self._make_controller()
        self.components = self._make_components()
        self._ctrl_period = _period_steps("controller.daq_rate", sc.controller.daq_rate_hz, dt)
        periods = [_period_steps(c.name, c.rate_hz, dt) for c in self.components] + [self._ctrl_period]
        self._periods = periods[:-1]
        self._tick = math.gcd(*periods) if sc.controller.jitter_s == 0 else 1
        self._schedule_steps = math.lcm(*periods)  # every periodic update comes round together
        self._step1, self._step2 = step_function_addresses()
        #: the compiled loop (:mod:`lft_twin.compiled_loop`), or None with ``[scene] loop = "readable"``;
        #: its ``unsupported`` names what keeps a scene on the readable loop
        self.compiled_loop = CompiledLoop(self) if sc.scene.loop == "compiled" else None

    # ------------------------------------------------------------------------------------------ build
    def _init_state(self) -> None:
        m, d, ix, lay = self.model, self.data, self.scene.index, self.scene.layout
        if ix.lift_joint >= 0:  # guides raised at power-up (procedure step 2 starts raised)
            d.qpos[m.jnt_qposadr[ix.lift_joint]] = lay.track_lift_m
        if ix.extension_joint >= 0:
            stroke = float(m.jnt_range[ix.extension_joint][1])
            if ix.lift_joint >= 0:
                d.qpos[m.jnt_qposadr[ix.extension_joint]] = stroke
            else:  # pneumatic-only scene: start just clear of the surface
                gap = lay.contact_extension_m - (self.sample_params.thickness_m - lay.nominal_sample_thickness_m) - 5e-4
                d.qpos[m.jnt_qposadr[ix.extension_joint]] = min(max(gap, 0.0), stroke)
        mujoco.mj_forward(m, d)

    def _kernel_arrays(self) -> dict:
        sp, m, ix = self.sample_params, self.model, self.scene.index
        has_patch = ix.sample_body >= 0
        if has_patch:
            grid = make_grid(sp.length_m, sp.width_m, sp.thickness_m, self.patch_params.nx, self.patch_params.ny,
                             sp.edge_radius_m)
            pressing = dof_inertia(m, int(m.jnt_dofadr[ix.extension_joint])) if ix.extension_joint >= 0 else \
                float(m.body_subtreemass[ix.sample_body])
            self._pressing_mass_kg = pressing
            zeta = self.patch_params.damping_ratio if self.patch_params.damping_ratio is not None \
                else self.material.bed_damping_ratio
            k, c = bed_coefficients(grid, self.material.normal_modulus_pa, sp.thickness_m, zeta, pressing)
        else:
            grid = make_grid(0.01, 0.01, 0.01, 2, 1)
            k = c = np.zeros(grid.n)
        self.grid = grid
        n = grid.n
        regions = np.array([(x0, x1, z) for x0, x1, z, _ in self.scene.surface_regions] or [(0.0, 0.0, -1e9)], float)
        ixa = np.zeros(K.IX_SIZE, np.int64)
        ixa[K.IX_SAMPLE_BODY] = max(ix.sample_body, 0)
        ixa[K.IX_SAMPLE_ROOT] = int(m.body_rootid[ix.sample_body]) if has_patch else 0
        ixa[K.IX_FRICTION_ACT] = max(ix.friction_actuator, 0)
        ixa[K.IX_SERVO_ACT] = max(ix.servo_actuator, 0)
        drive_joint = ix.nut_joint if ix.nut_joint >= 0 else ix.arm_joint
        ixa[K.IX_DRIVE_QPOS] = int(m.jnt_qposadr[drive_joint]) if drive_joint >= 0 else 0
        ixa[K.IX_DRIVE_DOF] = int(m.jnt_dofadr[drive_joint]) if drive_joint >= 0 else 0
        ixa[K.IX_HAS_PATCH] = int(has_patch)
        ixa[K.IX_HAS_DRIVE] = int(drive_joint >= 0)
        ixa[K.IX_WATCH_DOF0] = 0
        ixa[K.IX_WATCH_NDOF] = m.nv
        return {
            "ix": ixa, "prm": np.zeros(K.PR_SIZE), "node_local": grid.local_m, "wear_depth": np.zeros(n),
            "node_k": np.ascontiguousarray(k, float), "node_c": np.ascontiguousarray(c, float),
            "node_area": grid.area_m2.copy(), "mu": np.zeros(n), "regions": regions,
            "out_pressure": np.zeros(n), "out_pen": np.zeros(n), "out_speed": np.zeros(n),
            "scal": np.zeros(K.SC_SIZE), "drive_state": np.zeros(2),
            "ref_pos": np.zeros(1), "ref_vel": np.zeros(1), "ref_i": np.zeros(1, np.int64),
            "work": np.zeros((K.WK_SIZE, n)),
        }

    def _fill_kernel_params(self) -> None:
        sp, pp = self.servo_params, self.patch_params
        p = self.arrays["prm"]
        p[K.PR_V_REG] = pp.friction_v_reg_m_per_s
        p[K.PR_MAX_PEN] = pp.max_penetration_m
        p[K.PR_MAX_PRESSURE] = pp.max_pressure_pa
        p[K.PR_MAX_SPEED] = MAX_DOF_SPEED
        p[K.PR_KPP] = sp.kpp_per_s
        p[K.PR_KVP] = sp.speed_p_gain_nm_s_per_rad
        p[K.PR_KVI] = sp.speed_i_gain_nm_per_rad
        p[K.PR_VFF] = sp.vff
        p[K.PR_TORQUE_LIMIT] = sp.torque_limit
        p[K.PR_LEAD] = sp.lead_m / sp.belt_ratio
        p[K.PR_ENC_RES] = sp.lead_m / sp.belt_ratio / 2**20  # 20-bit encoder, one count of carriage travel
        p[K.PR_DT] = self.dt_s
        p[K.PR_MOTOR_SPEED_LIMIT] = sp.max_speed_rpm * 2 * math.pi / 60.0

    def _modes(self) -> list[Mode]:
        """Linear modes of the scene (:func:`lft_twin.stability.coupled_modes`) with the contact bed
        on the piston-extension and pitch dofs and the compliant screw at its stiffest position."""
        m, ix = self.model, self.scene.index
        extra = {}
        k = self.arrays["node_k"]
        if ix.sample_body >= 0 and k.sum() > 0:
            if ix.extension_joint >= 0:
                extra[int(m.jnt_dofadr[ix.extension_joint])] = (float(k.sum()), "contact patch normal bed")
            if ix.pitch_joint >= 0:
                x = self.grid.local_m[:, 0]
                extra[int(m.jnt_dofadr[ix.pitch_joint])] = (float((k * x * x).sum()), "contact bed in pitch")
        extra_modes = []
        c = self.arrays["node_c"]
        if ix.sample_body >= 0 and c.sum() > 0:
            # the bed's damping is an explicit force (xfrc_applied): stable only for c h / m < 2, i.e.
            # a "mode" with omega = c / m in the 2 / omega limit (the rate the damper removes speed)
            if ix.extension_joint >= 0:
                mass = dof_inertia(m, int(m.jnt_dofadr[ix.extension_joint]))
                extra_modes.append(Mode("contact bed damping (explicit), normal", float(c.sum()) / mass))
            if ix.pitch_joint >= 0:
                x = self.grid.local_m[:, 0]
                inertia = dof_inertia(m, int(m.jnt_dofadr[ix.pitch_joint]))
                extra_modes.append(Mode("contact bed damping (explicit), pitch", float((c * x * x).sum()) / inertia))
        override = {}
        if ix.nut_joint >= 0:
            p = self.scene.info["drive"]["params"]
            lay = self.scene.layout
            override[ix.arm_joint] = max(p.screw_stiffness_n_per_m(x) for x in (lay.origin_x_m, lay.scale_x_m))
        return coupled_modes(m, extra, override) + extra_modes

    def _true_readers(self):
        """Functions giving the plant's true normal force (N), friction-cell force (N) and carriage
        position (m) now; the views and indices are fetched once (they are read every DAQ loop)."""
        m, d, ix = self.model, self.data, self.scene.index
        sensordata, qpos = d.sensordata, d.qpos
        adr = ix.normal_cell_sensor_adr

        def normal() -> float:
            # force sensor: force on the fixture from the piston, in the site frame; compression is -z
            return -float(sensordata[adr + 2])

        def friction() -> float:
            return -k_cell * float(qpos[q_cell])  # tension when the arm pulls ahead of the carriage

        def position() -> float:  # the drive's analog monitor: its own encoder (the nut when compliant)
            return float(qpos[q_drive])

        def zero() -> float:
            return 0.0

        k_cell = float(m.jnt_stiffness[ix.cell_joint]) if ix.cell_joint >= 0 else 0.0
        q_cell = int(m.jnt_qposadr[ix.cell_joint]) if ix.cell_joint >= 0 else -1
        drive_joint = ix.nut_joint if ix.nut_joint >= 0 else ix.arm_joint
        q_drive = int(m.jnt_qposadr[drive_joint]) if drive_joint >= 0 else -1
        return (normal if adr >= 0 else zero, friction if q_cell >= 0 else zero, position if q_drive >= 0 else zero)

    def _make_daq(self) -> SimDaq:
        ix = self.scene.index
        true_normal, true_friction, true_position = self._true_readers()
        return SimDaq(DaqScaling.load(),
                      normal_cell=LoadCell(NORMAL_CELL, self._rng["normal"]) if ix.normal_cell_sensor_adr >= 0 else None,
                      friction_cell=LoadCell(FRICTION_CELL, self._rng["friction"]) if ix.cell_joint >= 0 else None,
                      true_normal_n=true_normal, true_friction_n=true_friction, true_position_m=true_position)

    def _make_controller(self):
        sc = self.scenario
        pid_path = sc.controller.pid_file
        pid = LabviewPid(PidParams.load(pid_path))
        scaling = self.daq.scaling
        if sc.controller.program == "load_steps":
            return LoadStepProgram(self.daq, scaling, pid, sc.controller.load_steps)
        seq = dataclasses.replace(SequenceParams.load(), load_setpoint_n=sc.test.normal_load_n,
                                  n_runin_runs=sc.test.n_runin_runs, n_measured_runs=sc.test.n_measured_runs)
        return MainVi(self.daq, scaling, pid, TestSequence(seq))

    def _require(self, comp_name: str, parts) -> None:
        for p in parts:
            alts = p.split("|")
            if not any(self.scene.has(a) for a in alts):
                raise BuildError(f"{self.scenario.source}: component '{comp_name}' needs part "
                                 f"{' or '.join(map(repr, alts))}, which the scene does not have; add it to [scene] parts")

    def _make_components(self) -> list:
        """The plant components the scene's parts call for, in update order."""
        sc, ctx, scene, r = self.scenario, self.ctx, self.scene, self.scenario.rates
        lay = scene.layout
        comps = []
        daq_hz = sc.controller.daq_rate_hz
        if sc.controller.program == "sequence":
            self._require("test sequence", ("drive", "track_lift", "cylinder", "sample", "scale"))
        if scene.has("drive"):
            positions = {"origin": lay.origin_x_m, "pos1": lay.pos1_x_m, "pos2": lay.scale_x_m}
            speeds = {"origin": sc.test.travel_speed_m_per_s, "pos1": sc.test.sliding_speed_m_per_s,
                      "pos2": sc.test.travel_speed_m_per_s}
            comps.append(ServoDriveComponent(ctx, daq_hz, params=self.servo_params, positions_m=positions,
                                             speeds_m_per_s=speeds))
            brush = scene.info.get("brush", {}).get("drag_n", 0.0)
            rails = scene.info.get("rails", {}).get("block_friction_n", 0.0)
            comps.append(CarriageDragComponent(ctx, daq_hz, rail_friction_n=rails, brush_drag_n=brush))
            if scene.info["drive"]["screw"] == "compliant":
                comps.append(ScrewStiffnessComponent(ctx, r.pneumatics_hz, drive_params=scene.info["drive"]["params"]))
        if scene.has("track_lift"):
            li = scene.info["track_lift"]
            comps.append(TrackLiftComponent(ctx, r.pneumatics_hz, total_force_n=li["total_force_n"],
                                            time_constant_s=li["time_constant_s"]))
        if scene.has("cylinder"):
            comps.append(PneumaticComponent(ctx, r.pneumatics_hz, chain=self.pneumatic))
        if scene.has("sample"):
            sp = self.sample_params
            self.thermal = SampleThermal(ThermalParams(), area_m2=sp.area_m2, thickness_m=sp.thickness_m,
                                         density_kg_m3=self.material.density_kg_m3,
                                         specific_heat_j_per_kg_k=self.material.specific_heat_j_per_kg_k,
                                         ambient_c=sc.test.ambient_temp_c, dt_s=1.0 / r.thermal_hz)
            law = make_friction_law(sc.contact.friction_law, sc.contact.friction_params)
            self.friction_law = law
            comps.append(FrictionLawComponent(ctx, r.friction_hz, law=law,
                                              temperature=lambda: self.thermal.state.layer_c,
                                              memory_length_m=self.patch_params.friction_memory_length_m))
            wlaw = make_wear_law(sc.contact.wear_law, sc.contact.wear_params)
            self.wear = WearComponent(ctx, r.wear_hz, law=wlaw, density_kg_m3=self.material.density_kg_m3,
                                      abrasive_regions=scene.surface_regions,
                                      thickness_m=sp.thickness_m,
                                      pressing_mass_kg=self._pressing_mass_kg,
                                      max_strain=self.patch_params.max_penetration_m / sp.thickness_m,
                                      temperature=lambda: self.thermal.state.layer_c)
            comps.append(self.wear)
            comps.append(ThermalComponent(ctx, r.thermal_hz, model=self.thermal))
        else:
            self.thermal = None
            self.wear = None
        if scene.has("scale") and scene.has("sample"):
            half = lay.scale_pan_half_m
            comps.append(ScaleComponent(ctx, daq_hz, scale=Scale(ScaleParams(), self._rng["scale"]),
                                        pan_x_m=(lay.scale_x_m - half, lay.scale_x_m + half)))
        for c in comps:
            self._require(c.name, c.requires)
        return comps

    # ------------------------------------------------------------------------------------------ run
    def _diverged(self, status: int, t_s: float) -> DivergenceError:
        m, d, a = self.model, self.data, self.arrays
        dt = self.dt_s
        if status == 2:
            pen = float(a["scal"][K.SC_MAX_PEN])
            msg = divergence_message(component="contact patch", t_s=t_s,
                                     what=f"node penetration {pen * 1e3:.2f} mm above its bound "
                                          f"{self.patch_params.max_penetration_m * 1e3:.2f} mm",
                                     cause="normal load far above what the sample's stiffness carries, or a "
                                           "timestep too large for the contact bed; reduce the timestep",
                                     modes=self.modes, timestep_s=dt)
        elif status == 4:
            msg = divergence_message(component="contact patch", t_s=t_s,
                                     what=f"node pressure above {self.patch_params.max_pressure_pa / 1e6:g} MPa",
                                     cause="the sample hit the surface edge-on or the bed went unstable; reduce the timestep",
                                     modes=self.modes, timestep_s=dt)
        else:
            dof = int(np.nanargmax(np.where(np.isfinite(d.qvel), np.abs(d.qvel), np.inf)))
            jnt = int(m.dof_jntid[dof])
            name = m.joint(jnt).name
            part = name.split("/")[0]
            what = "non-finite state" if status == 1 else f"speed {abs(d.qvel[dof]):.3g} above {MAX_DOF_SPEED:g}"
            msg = divergence_message(component=f"part '{part}' (joint {name})", t_s=t_s, what=what,
                                     cause="a stiff element integrated with too large a timestep; reduce the "
                                           "timestep or soften the element", modes=self.modes, timestep_s=dt)
        return DivergenceError(msg)

    def _check_warnings(self, t_s: float) -> None:
        d = self.data
        for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQPOS):
            if d.warning[int(w)].number > 0:
                raise DivergenceError(divergence_message(
                    component="MuJoCo", t_s=t_s, what=f"warning {w.name}", cause="unstable integration",
                    modes=self.modes, timestep_s=self.dt_s))
        if d.energy[1] > MAX_KINETIC_ENERGY_J:
            raise DivergenceError(divergence_message(
                component="rig", t_s=t_s, what=f"kinetic energy {d.energy[1]:.3g} J above {MAX_KINETIC_ENERGY_J:g} J",
                cause="energy injected by an explicit stiff element", modes=self.modes, timestep_s=self.dt_s))

    def run(self, *, max_sim_time_s: float | None = None, progress=None, on_run=None, operator=None,
            sink=None) -> SimulationResult:
        """Run the scenario's program to its end (sequence DONE, or the load-step duration).

        Parameters
        ----------
        max_sim_time_s : float, optional
            Hard limit on simulated time, s (default: generous estimate from the scenario).
        progress : callable, optional
            ``progress(sim_time_s, expected_total_s, text)`` called about twice per simulated second.
        on_run : callable, optional
            ``on_run(summary)`` called with each :class:`RunSummary` as the run ends.
        operator : callable, optional
            ``operator(t_s, daq)`` called before every controller loop: the operator's hand on the
            buttons (``daq.di``). Default: press the green button at :data:`START_PRESS_S`.
            With the fast-forward fidelity, a press that falls inside a jump is seen at the next
            controller loop after it.
        sink : callable, optional
            ``sink(series, poses, patch, runs)`` called at the end of every run with what was logged
            since the previous call (:class:`SeriesLog`, :class:`PoseLog`, :class:`PatchLog` or
            None, and a list with the run's :class:`RunSummary`), which the loop then forgets:
            memory does not grow with the number of runs (a run summary is a few hundred bytes and
            all are kept). The result's logs then hold only what was logged after the last run.
        """
        sc = self.scenario
        m, d, a = self.model, self.data, self.arrays
        dt = self.dt_s
        load_steps = sc.controller.program == "load_steps"
        expected = self.expected_duration_s()
        t_limit = max_sim_time_s if max_sim_time_s is not None else (expected * 3.0 + 60.0)
        lay = self.scene.layout
        trim = sc.test.steady_window_trim * lay.sliding_distance_m
        rec_log = SeriesRecorder(self, pose_every=max(int(round(1.0 / (sc.rates.pose_hz * dt))), 1),
                                 patch_every=max(int(round(1.0 / (sc.rates.patch_hz * dt))), 1))

        def on_slide_end(t):
            self._apply_mass_loss()
            rec_log.wear_profile(t, a["wear_depth"])

        def run_done(summary):
            if sink is not None:
                sink(*rec_log.take(), [summary])
            if on_run is not None:
                on_run(summary)

        book = RunBook(load_steps=load_steps, window_m=(lay.origin_x_m + trim, lay.pos1_x_m - trim), wear=self.wear,
                       on_slide_end=on_slide_end, on_run=run_done)
        ff = FastForward(self, sc.scene.fast_forward, self._schedule_steps) \
            if sc.scene.fidelity == "fast_forward" and not load_steps else None
        ix = self.scene.index
        pitch_q = int(m.jnt_qposadr[ix.pitch_joint]) if ix.pitch_joint >= 0 else -1
        qpos, thermal = d.qpos, self.thermal
        comps, periods = self.components, self._periods
        next_due = [0] * len(comps)
        ctrl_next = 0
        ctrl_last_t = -self._ctrl_period * dt
        jit = sc.controller.jitter_s
        rng_j = self._rng["jitter"]
        n_chunk = 1 if jit > 0 else self._tick
        k = 0
        wall0 = time.perf_counter()
        next_progress = 0.0
        run_chunk = K.run_chunk
        step1, step2, m_ptr, d_ptr = self._step1, self._step2, m._address, d._address
        # The mjData/mjModel arrays are views whose memory stays put for the life of the data:
        # fetch them once (each attribute access builds a new numpy view, about 0.4 us).
        kernel_args = (d.qpos, d.qvel, d.xpos, d.xmat, d.xipos, d.cvel, d.subtree_com, d.actuator_velocity,
                       d.ctrl, d.xfrc_applied, m.actuator_biasprm,
                       a["ix"], a["prm"], a["node_local"], a["wear_depth"], a["node_k"], a["node_c"],
                       a["node_area"], a["mu"], a["regions"], a["out_pressure"], a["out_pen"], a["out_speed"],
                       a["scal"], a["drive_state"])
        seg = self.compiled_loop if self.compiled_loop is not None and self.compiled_loop.unsupported is None \
            and operator is None and not load_steps else None
        if seg is not None:
            seg.set_snapshot_periods(rec_log.pose_every, rec_log.patch_every)
        compiled_steps = 0
        t_seg_from = START_PRESS_S[1]  # the default operator's hand is on the start button before this
        plan_due = False
        while True:
            # ---- fast-forward, after the physics of a controller loop: a quasi-steady jump when
            # nothing fast is going on
            if plan_due:
                plan_due = False
                n_jump = ff.plan(k)
                if n_jump:
                    ff.jump(k, n_jump)
                    k += n_jump
                    ctrl_next += n_jump
                    ctrl_last_t += n_jump * dt
                    next_due = [n + n_jump for n in next_due]
            t = k * dt
            # ---- the compiled loop, while nothing needs Python (lft_twin.compiled_loop)
            if seg is not None and k >= ctrl_next and t >= t_seg_from:
                t_stop = min(t_limit, next_progress) if progress is not None else t_limit
                done = seg.segment(k, ctrl_next, ctrl_last_t, next_due, t_limit=t_stop, done_grace_s=DONE_GRACE_S,
                                   ff=ff, book=book, rec_log=rec_log, kernel_args=kernel_args)
                if done is not None:
                    compiled_steps += done[0] - k
                    k, ctrl_next, ctrl_last_t, reason = done
                    self._check_warnings(k * dt)
                    plan_due = reason == SEGMENT_FF_PENDING and ff is not None
                    continue
            # ---- controller (Main.vi) at the DAQ rate, with optional jitter
            if k >= ctrl_next:
                if operator is not None:
                    operator(t, self.daq)
                elif not load_steps:
                    self.daq.di["start_button"] = START_PRESS_S[0] <= t < START_PRESS_S[1]
                self.controller.step(t, t - ctrl_last_t)
                ctrl_last_t = t
                nxt = self._ctrl_period
                if jit > 0:
                    nxt = max(1, int(round((self._ctrl_period * dt + rng_j.normal(0.0, jit)) / dt)))
                ctrl_next = k + nxt
                rec = self.controller.last
                cof = cof_of(rec)
                rec_log.loop(t, rec, cof)
                if book.observe(t, rec, cof, temp_c=thermal.state.layer_c if thermal is not None else math.nan,
                                pitch_rad=float(qpos[pitch_q]) if pitch_q >= 0 else math.nan):
                    book.stop_reason = "stopped"
                    break
                if book.done_t is not None and (self.daq.di["drive_in_position"] or t - book.done_t > DONE_GRACE_S):
                    book.stop_reason = "sequence done"
                    break
                if load_steps and t >= sc.controller.duration_s:
                    book.stop_reason = "load-step duration reached"
                    break
                if t >= t_limit:
                    break
            # ---- plant components at their rates
            for i, c in enumerate(comps):
                if k >= next_due[i]:
                    c.update(t)
                    next_due[i] = k + periods[i]
            rec_log.snapshots(k, t)
            if progress is not None and t >= next_progress:
                progress(t, expected, "")
                next_progress = t + 0.5
            # ---- physics: advance to the next component update (the drive reference arrays are
            # replaced by the servo component on every new move, so they are passed fresh)
            status = run_chunk(step1, step2, m_ptr, d_ptr, n_chunk, *kernel_args, a["ref_pos"], a["ref_vel"], a["ref_i"],
                               a["work"])
            if status != 0:
                raise self._diverged(status, (k + int(a["scal"][K.SC_FAIL_STEP])) * dt)
            k += n_chunk
            if k % 200 < n_chunk:
                self._check_warnings(k * dt)
            plan_due = ff is not None and k >= ctrl_next
        wall = time.perf_counter() - wall0
        book.finish(k * dt)
        return SimulationResult(rec_log.series(), rec_log.poses(), rec_log.patch(), book.runs, k * dt, wall, k,
                                book.stop_reason, jumped_steps=ff.state.jumped_steps if ff else 0,
                                n_jumps=ff.state.n_jumps if ff else 0, compiled_steps=compiled_steps)

    def expected_duration_s(self) -> float:
        """Rough simulated duration of the scenario's program, s (for the progress bar and the limit)."""
        sc = self.scenario
        if sc.controller.program == "load_steps":
            return sc.controller.duration_s
        lay = self.scene.layout
        n = sc.test.n_runin_runs + sc.test.n_measured_runs
        slide = lay.sliding_distance_m / sc.test.sliding_speed_m_per_s
        travel = (lay.scale_x_m - lay.pos1_x_m + lay.scale_x_m - lay.origin_x_m) / sc.test.travel_speed_m_per_s
        return n * (slide + travel + 8.0)

    def _apply_mass_loss(self) -> None:
        """After every run: the worn sample's mass goes into the model (scale reads it)."""
        if self.wear is None:
            return
        m, b = self.model, self.scene.index.sample_body
        loss_kg = self.wear.state.run_loss_mg * 1e-6
        old = float(m.body_mass[b])
        new = max(old - loss_kg, 1e-6)
        m.body_mass[b] = new
        m.body_inertia[b] *= new / old
        mujoco.mj_setConst(m, self._scratch)
