"""Plant components stepped by the co-simulation loop at their own rates.

Each component declares ``name``, ``rate_hz`` and the parts it ``requires``; the loop checks once,
at build, that each rate's period is a whole number of physics steps, and refuses a component whose
part is missing. ``update(t_s)`` reads and writes the shared :class:`PlantContext` (mjModel/mjData
and the kernel's arrays) and keeps its own mutable state in ``state``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from lft_twin.contact.kernel import PR_MAX_PEN, SC_FRICTION_POWER
from lft_twin.controllers import daq as ch
from lft_twin.laws.fast import abrasive_pressure_into, mean_of, relax_speed, semi_empirical_rate_into, wear_apply
from lft_twin.laws.wear import SemiEmpirical, UNIT_SYSTEMS, call_wear_law
from lft_twin.plant.servo_drive import ServoParams, plan_scurve
from lft_twin.stability import DivergenceError


@dataclass
class PlantContext:
    """What components share: the model, its data and the kernel's arrays (see ``sim.py``)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    scene: object
    daq: object
    dt_s: float
    arrays: dict = field(default_factory=dict)


class Component:
    """Base class: a rate, the parts it needs, and an update."""

    name = "component"
    requires: tuple[str, ...] = ()

    def __init__(self, ctx: PlantContext, rate_hz: float):
        self.ctx = ctx
        self.rate_hz = float(rate_hz)
        self.period_s = 1.0 / self.rate_hz

    def update(self, t_s: float) -> None:  # pragma: no cover - interface
        raise NotImplementedError


# ----------------------------------------------------------------------------------------------
@dataclass
class ServoState:
    """Drive-side state: the active reference move and the motion status."""

    target_m: float
    moving: bool = False
    enabled: bool = False


class ServoDriveComponent(Component):
    """The ASD-A2 drive's command side: PR-path commands from digital edges -> S-curve moves.

    The position and speed loops themselves run every physics step in the compiled kernel; this
    component plans the reference the kernel follows and reports "in position" on a digital input.
    PR paths (the drive's stored positions; speed and acceleration set in the drive software,
    Appendix B): origin and position 2 at the travel speed, position 1 at the test speed.
    """

    name = "servo drive"
    requires = ("drive",)

    def __init__(self, ctx: PlantContext, rate_hz: float, *, params: ServoParams, positions_m: dict[str, float],
                 speeds_m_per_s: dict[str, float], in_position_tol_m: float = 1e-4):
        super().__init__(ctx, rate_hz)
        self.params = params
        self.positions_m = positions_m
        self.speeds_m_per_s = speeds_m_per_s
        self.tol_m = in_position_tol_m
        ix = ctx.scene.index
        self._drive_joint = ix.nut_joint if ix.nut_joint >= 0 else ix.arm_joint
        self._qadr = int(ctx.model.jnt_qposadr[self._drive_joint])
        x0 = float(ctx.data.qpos[self._qadr])
        self.state = ServoState(target_m=x0)
        self._set_reference(np.array([x0]), np.array([0.0]))

    def _set_reference(self, pos, vel) -> None:
        a = self.ctx.arrays
        a["ref_pos"] = np.ascontiguousarray(pos, dtype=np.float64)
        a["ref_vel"] = np.ascontiguousarray(vel, dtype=np.float64)
        a["ref_i"][0] = 0

    def _ref_now(self) -> tuple[float, float]:
        a = self.ctx.arrays
        k = min(int(a["ref_i"][0]), len(a["ref_pos"]) - 1)
        return float(a["ref_pos"][k]), float(a["ref_vel"][k])

    def command(self, which: str) -> None:
        """Start the PR path ``which`` ("origin", "pos1", "pos2") or "stop"."""
        x_ref, v_ref = self._ref_now()
        dt = self.ctx.dt_s
        if which == "stop":
            a_max = self.params.max_speed_m_per_s / max(self.params.ramp_time_s(self.params.max_speed_m_per_s), 1e-3)
            n = max(int(math.ceil(abs(v_ref) / a_max / dt)), 1)
            v = v_ref * (1.0 - np.arange(1, n + 1) / n)
            x = x_ref + np.cumsum(v) * dt
            self._set_reference(x, v)
            self.state.target_m = float(x[-1])
        else:
            x1 = self.positions_m[which]
            v = self.speeds_m_per_s[which]
            ramp = self.params.ramp_time_s(v)
            pos, vel = plan_scurve(x_ref, x1, v, ramp, self.params.s_curve_time_s, dt, params=self.params)
            self._set_reference(pos, vel)
            self.state.target_m = x1
        self.state.moving = True

    def update(self, t_s: float) -> None:
        daq = self.ctx.daq
        self.state.enabled = daq.do[ch.DO_DRIVE_ENABLE]
        for edge in daq.take_edges():
            if edge == ch.DO_DRIVE_GO_ORIGIN:
                self.command("origin")
            elif edge == ch.DO_DRIVE_GO_POS1:
                self.command("pos1")
            elif edge == ch.DO_DRIVE_GO_POS2:
                self.command("pos2")
            elif edge == ch.DO_DRIVE_STOP:
                self.command("stop")
        a = self.ctx.arrays
        done = int(a["ref_i"][0]) >= len(a["ref_pos"]) - 1
        x = float(self.ctx.data.qpos[self._qadr])
        in_pos = done and abs(x - self.state.target_m) < self.tol_m
        if in_pos:
            self.state.moving = False
        daq.di[ch.DI_DRIVE_IN_POSITION] = in_pos


# ----------------------------------------------------------------------------------------------
class PneumaticComponent(Component):
    """Regulator, tubing and chamber (:class:`lft_twin.plant.pneumatics.PneumaticChain`) -> piston force."""

    name = "pneumatic chain"
    requires = ("cylinder",)

    def __init__(self, ctx: PlantContext, rate_hz: float, *, chain):
        super().__init__(ctx, rate_hz)
        self.chain = chain
        m = ctx.model
        ix = ctx.scene.index
        self._q = int(m.jnt_qposadr[ix.extension_joint])
        self._v = int(m.jnt_dofadr[ix.extension_joint])
        self._act = ix.cylinder_actuator

    @property
    def state(self):
        """The chain's state (one place)."""
        return self.chain.state

    def update(self, t_s: float) -> None:
        d = self.ctx.data
        self.chain.step(self.period_s, self.ctx.daq.ao[ch.AO_REGULATOR], float(d.qpos[self._q]), float(d.qvel[self._v]))
        d.ctrl[self._act] = self.chain.force_n


# ----------------------------------------------------------------------------------------------
@dataclass
class LiftState:
    """Pressure fraction of the track-raising cylinders, 0..1."""

    fraction: float = 1.0


class TrackLiftComponent(Component):
    """Solenoid valves of the ten track-raising cylinders: first-order pressure, force on the lift."""

    name = "track-raising cylinders"
    requires = ("track_lift",)

    def __init__(self, ctx: PlantContext, rate_hz: float, *, total_force_n: float, time_constant_s: float,
                 raised: bool = True):
        super().__init__(ctx, rate_hz)
        self.total_force_n = total_force_n
        self._alpha = 1.0 - math.exp(-self.period_s / time_constant_s)
        self._act = ctx.scene.index.lift_actuator
        self.state = LiftState(1.0 if raised else 0.0)
        ctx.daq.do[ch.DO_GUIDES_RAISE] = raised
        ctx.data.ctrl[self._act] = self.total_force_n * self.state.fraction

    def update(self, t_s: float) -> None:
        target = 1.0 if self.ctx.daq.do[ch.DO_GUIDES_RAISE] else 0.0
        self.state.fraction += self._alpha * (target - self.state.fraction)
        self.ctx.data.ctrl[self._act] = self.total_force_n * self.state.fraction


# ----------------------------------------------------------------------------------------------
class CarriageDragComponent(Component):
    """Coulomb drag on the carriage: rail blocks always, the brush when its solenoid is down."""

    name = "carriage drag (rails, brush)"
    requires = ("drive",)

    def __init__(self, ctx: PlantContext, rate_hz: float, *, rail_friction_n: float, brush_drag_n: float):
        super().__init__(ctx, rate_hz)
        self.rail_friction_n = rail_friction_n
        self.brush_drag_n = brush_drag_n
        self._t = ctx.scene.index.carriage_tendon
        self._down = None  # brush solenoid state last written to the model (None: not yet)
        self.state = None

    def update(self, t_s: float) -> None:
        down = self.ctx.daq.do[ch.DO_BRUSH_DOWN]
        if down is not self._down:  # the model field is written when the brush moves, not every loop
            self._down = down
            self.ctx.model.tendon_frictionloss[self._t] = self.rail_friction_n + (self.brush_drag_n if down else 0.0)


# ----------------------------------------------------------------------------------------------
class ScrewStiffnessComponent(Component):
    """Compliant ball screw: k(a) = A E L / (a (L - a)) follows the nut position."""

    name = "compliant ball screw"
    requires = ("drive",)

    def __init__(self, ctx: PlantContext, rate_hz: float, *, drive_params):
        super().__init__(ctx, rate_hz)
        self.p = drive_params
        ix = ctx.scene.index
        self._nut_q = int(ctx.model.jnt_qposadr[ix.nut_joint])
        self._arm = ix.arm_joint
        self.state = None

    def update(self, t_s: float) -> None:
        self.ctx.model.jnt_stiffness[self._arm] = self.p.screw_stiffness_n_per_m(float(self.ctx.data.qpos[self._nut_q]))


# ----------------------------------------------------------------------------------------------
@dataclass
class FrictionMemoryState:
    """Sliding speed each node's friction has adapted to, m/s (shape (N,))."""

    speed_m_per_s: np.ndarray


class FrictionLawComponent(Component):
    """Evaluates the friction law on every node; the kernel holds mu between updates.

    Friction memory: rubber friction does not follow a change of sliding speed at once but over a
    slip distance ``memory_length_m`` (the steady law is a steady state). Each node's law is
    evaluated at a speed that relaxes toward its current speed over that distance,
    ``v_eff += (|v| - v_eff) (1 - exp(-|v| dt / D))``; ``memory_length_m = 0`` switches it off.
    It was added against a stick-slip limit cycle that turned out to be an artefact of the
    friction's direction (it acted along the pitched sample instead of the track,
    ``docs/low_speed_stick_slip.md``). With the friction along the track the twin no longer
    stick-slips without the memory: at 0.2 MPa and 5 and 10 mm/s, and at 0.4 MPa and 50 mm/s
    (8 x 8 nodes), 0.5 mm and 0 give the same mean friction to 0.1 N and the same pitch scatter to
    0.04 mrad. It is kept as the physical adaptation it models.
    """

    name = "friction law"
    requires = ("sample",)

    def __init__(self, ctx: PlantContext, rate_hz: float, *, law, temperature, memory_length_m: float = 0.0):
        super().__init__(ctx, rate_hz)
        self.law = law
        self.temperature = temperature  # callable -> degC of the contact layer
        self.memory_length_m = float(memory_length_m)
        n = ctx.arrays["mu"].shape[0]
        self.state = FrictionMemoryState(np.zeros(n))
        self._temp = np.zeros(n)
        self._mu_into = getattr(law, "mu_into", None)

    def update(self, t_s: float) -> None:
        a = self.ctx.arrays
        v = a["out_speed"]
        if self.memory_length_m > 0:
            # compiled form of: state += (v - state) * -expm1(-v dt / D)
            relax_speed(self.state.speed_m_per_s, v, self.period_s / self.memory_length_m)
            v = self.state.speed_m_per_s
        if self._mu_into is not None:  # the law's compiled fast path (held to its mu() by the tests)
            self._mu_into(a["mu"], v, a["out_pressure"], self.temperature())
            return
        self._temp.fill(self.temperature())
        a["mu"][:] = self.law.mu(v, a["out_pressure"], self._temp)


# ----------------------------------------------------------------------------------------------
@dataclass
class WearState:
    """Wear bookkeeping (node depths live in the kernel array ``wear_depth``)."""

    run_loss_mg: float = 0.0
    total_loss_mg: float = 0.0
    sliding_distance_m: float = 0.0


#: Thinnest rubber a node may keep, m (assumed 0.5 mm: below it the sample is worn through and
#: the Winkler bed of a thin layer no longer describes it).
MIN_RUBBER_LEFT_M = 5e-4


def semi_empirical_args(law) -> tuple | None:
    """Arguments of :func:`lft_twin.laws.fast.semi_empirical_rate_into` after the node arrays for a
    :class:`~lft_twin.laws.wear.SemiEmpirical` law (None for any other law)."""
    if type(law) is not SemiEmpirical:
        return None
    pa_per_unit, m_per_s_per_unit, mg_per_m_per_unit = UNIT_SYSTEMS[law.unit_system]
    return (law.K_over_H, law.C1, law.slip_ratio ** law.C2, law.C3, float(pa_per_unit), float(m_per_s_per_unit),
            float(mg_per_m_per_unit))


class WearComponent(Component):
    """Node-based wear (chapter 5): each node over an abrasive surface loses mass by the wear law
    with its own pressure and speed, weighted by its area, and recedes by dm / (rho A).

    A worn node is a thinner rubber column, so its bed stiffness k_i = E A_i / (t - w_i) rises with
    its wear depth w_i (damping with sqrt of the total stiffness, the bed's damping ratio kept), and
    the penetration bound is the same strain of the rubber left. A node worn down to
    :data:`MIN_RUBBER_LEFT_M`, or a bed stiffened past the timestep's stability limit, stops the run
    with a message (never a silent number).
    """

    name = "wear"
    requires = ("sample",)

    def __init__(self, ctx: PlantContext, rate_hz: float, *, law, density_kg_m3: float, abrasive_regions,
                 thickness_m: float, pressing_mass_kg: float, max_strain: float, temperature=None):
        super().__init__(ctx, rate_hz)
        self.law = law
        self.rho = density_kg_m3
        self.regions = [(x0, x1) for x0, x1, _, abrasive in abrasive_regions if abrasive]
        a = ctx.arrays
        self._area = a["node_area"]
        self._total_area = float(self._area.sum())
        self._local_x = a["node_local"][:, 0].copy()
        self._body = ctx.scene.index.sample_body
        self._thickness = thickness_m
        self._pressing = pressing_mass_kg
        self._max_strain = max_strain
        self._temperature = temperature  # callable -> contact-layer degC, for laws that need it
        self._k_new: np.ndarray | None = None  # the unworn bed, taken at the first update
        #: abrasive regions as an (R, 2) array of start and end, m (for the compiled paths)
        self.regions_m = np.array(self.regions, float).reshape(len(self.regions), 2)
        #: the semi-empirical law's parameters for its compiled path
        #: (:func:`lft_twin.laws.fast.semi_empirical_rate_into`), None for any other law
        self.fast_law = semi_empirical_args(law)
        self._p = np.zeros_like(self._area)
        self._rate = np.zeros_like(self._area)
        self.state = WearState()
        self.open_window()

    def _take_unworn_bed(self) -> None:
        """Keep the unworn bed (k, c) as the kernel arrays hold it when the run starts."""
        a = self.ctx.arrays
        self._k_new = a["node_k"].copy()  # the kernel's bed is built for the unworn sample, E A_i / t
        self._c0 = a["node_c"].copy()
        self._k0_total = float(a["node_k"].sum())
        # the timestep check is about wear stiffening the bed: skip it if the bed is already past
        # the limit at the start (a stability study that switched the build check off)
        self._check_dt = math.sqrt(self._k0_total / self._pressing) * self.ctx.dt_s <= 2.0

    def worn_through_error(self, t_s: float, thinnest_m: float) -> DivergenceError:
        """The error that stops a run whose sample is worn through (``thinnest_m``: rubber left, m)."""
        return DivergenceError(f"sample worn through at t = {t_s:.3f} s: a contact node has "
                               f"{thinnest_m * 1e3:.2f} mm of rubber left (minimum {MIN_RUBBER_LEFT_M * 1e3:g} mm); "
                               f"mount a new sample or shorten the campaign")

    def bed_unstable_error(self, t_s: float, thinnest_m: float, omega_rad_s: float) -> DivergenceError:
        """The error that stops a run whose worn bed is too stiff for the timestep."""
        return DivergenceError(f"contact patch at t = {t_s:.3f} s: the worn sample ({thinnest_m * 1e3:.2f} mm left) "
                               f"stiffens the contact bed to {omega_rad_s / (2 * math.pi):.0f} Hz, above the stability "
                               f"limit of the timestep {self.ctx.dt_s:g} s (largest stable timestep about "
                               f"{2.0 / omega_rad_s:.2e} s); reduce the timestep")

    def bed_arrays(self) -> tuple:
        """What :func:`lft_twin.laws.fast.wear_apply` needs besides ``dm`` (the compiled loop calls it too)."""
        a = self.ctx.arrays
        if self._k_new is None:
            self._take_unworn_bed()
        return (a["wear_depth"], self.rho, self._area, self._thickness, MIN_RUBBER_LEFT_M, self._k_new, self._c0,
                self._k0_total, a["node_k"], a["node_c"], a["prm"], PR_MAX_PEN, self._max_strain, self._pressing)

    def _abrasive(self, x_body_m: float) -> np.ndarray:
        """Which nodes are over an abrasive region with the sample at ``x_body_m``, shape (N,)."""
        x = x_body_m + self._local_x
        mask = np.zeros(x.shape, bool)
        for x0, x1 in self.regions:
            mask |= (x >= x0) & (x <= x1)
        return mask

    def update(self, t_s: float) -> None:
        a = self.ctx.arrays
        x_body = float(self.ctx.data.xpos[self._body, 0])
        if self.fast_law is not None:  # the semi-empirical law's compiled path (held to the law by the tests)
            pressed = abrasive_pressure_into(self._p, a["out_pressure"], self._local_x, x_body, self.regions_m)
            semi_empirical_rate_into(self._rate, self._p, a["out_speed"], self._area, self._total_area, *self.fast_law)
            rate = self._rate
        else:
            p = np.where(self._abrasive(x_body), a["out_pressure"], 0.0)
            temp = self._temperature() if self._temperature is not None else None
            rate = call_wear_law(self.law, p, a["out_speed"], self._area, self._total_area, mu=a["mu"], temp_c=temp)
            pressed = bool(np.any(p > 0))
        sliding = mean_of(a["out_speed"]) * self.period_s if pressed else 0.0
        self._apply(t_s, rate * self.period_s, sliding)  # mg per node
        self._window_dm += rate * self.period_s
        self._window_sliding_m += sliding
        self._window_s += self.period_s

    def _apply(self, t_s: float, dm: np.ndarray, sliding_m: float) -> None:
        """Recede the nodes by the mass ``dm`` (mg per node, shape (N,)) and book it: each node's
        bed stiffness becomes E A_i / (t - w_i), the damping follows sqrt of the total stiffness
        (the bed's damping ratio kept), and the penetration bound is the same strain of the rubber
        left (compiled: :func:`lft_twin.laws.fast.wear_apply`)."""
        loss, thinnest, omega = wear_apply(dm, *self.bed_arrays())
        if thinnest < MIN_RUBBER_LEFT_M:
            raise self.worn_through_error(t_s, thinnest)
        if self._check_dt and omega * self.ctx.dt_s > 2.0:
            raise self.bed_unstable_error(t_s, thinnest, omega)
        self.state.run_loss_mg += loss
        self.state.total_loss_mg += loss
        self.state.sliding_distance_m += sliding_m

    # ---- fast-forward (lft_twin.fast_forward): rates averaged over a window, then a jump
    def open_window(self) -> None:
        """Start averaging the wear rates anew."""
        self._window_dm = np.zeros_like(self._area)
        self._window_sliding_m = 0.0
        self._window_s = 0.0

    def window_rate(self) -> float:
        """Mean total wear rate over the window, mg/s."""
        return float(self._window_dm.sum()) / self._window_s if self._window_s > 0 else 0.0

    def advance(self, t_s: float, duration_s: float) -> None:
        """Wear ``duration_s`` (s) more at the window's mean rate per node (a quasi-steady jump)."""
        if self._window_s <= 0.0:
            return
        f = duration_s / self._window_s
        self._apply(t_s, self._window_dm * f, self._window_sliding_m * f)

    def distance_to_edge_m(self, direction: float) -> float:
        """Distance the sample can move along the track in the direction of ``direction`` (its
        sign) before a node reaches an abrasive-region edge, m (``inf`` with no edge ahead)."""
        if not self.regions:
            return math.inf
        x = float(self.ctx.data.xpos[self._body, 0]) + self._local_x
        ahead = (self.regions_m.reshape(1, -1) - x[:, None]) * (1.0 if direction >= 0 else -1.0)
        ahead = ahead[ahead > 0.0]
        return float(ahead.min()) if ahead.size else math.inf

    def same_regions_after(self, dx_m: float) -> bool:
        """Whether every node stays on the same side of every abrasive-region edge when the sample
        moves ``dx_m`` (m) along the track (a jump must not carry a node over an edge)."""
        x = float(self.ctx.data.xpos[self._body, 0])
        return bool(np.array_equal(self._abrasive(x), self._abrasive(x + dx_m)))


class ThermalComponent(Component):
    """Two-node sample temperature (:mod:`lft_twin.plant.thermal`) heated by the friction power."""

    name = "sample temperature"
    requires = ("sample",)

    def __init__(self, ctx: PlantContext, rate_hz: float, *, model):
        super().__init__(ctx, rate_hz)
        self.model = model
        self.open_window()

    @property
    def state(self):
        """Layer and bulk temperatures."""
        return self.model.state

    def update(self, t_s: float) -> None:
        power = float(self.ctx.arrays["scal"][SC_FRICTION_POWER])
        self.model.step(power)
        self._window_j += power * self.period_s
        self._window_s += self.period_s

    # ---- fast-forward (lft_twin.fast_forward)
    def open_window(self) -> None:
        """Start averaging the friction power anew."""
        self._window_j = 0.0
        self._window_s = 0.0

    def window_rate(self) -> float:
        """Mean friction power over the window, W."""
        return self._window_j / self._window_s if self._window_s > 0 else 0.0

    def advance(self, t_s: float, duration_s: float) -> None:
        """Advance the temperatures exactly over ``duration_s`` (s) at the window's mean power."""
        power = self._window_j / self._window_s if self._window_s > 0 else 0.0
        self.model.advance(power, duration_s)


# ----------------------------------------------------------------------------------------------
@dataclass
class ScaleState:
    """Time the sample has rested on the pan, s (negative: not on the pan), and of the last line."""

    on_pan_since_s: float = -1.0
    last_line_s: float = -1.0e9


#: Interval between the scale's RS232 lines, s (assumed: the USS-DBS15 streams about 10 per second).
SCALE_LINE_PERIOD_S = 0.1


class ScaleComponent(Component):
    """The scale at position 2: sends an RS232 line every period (US while settling, ST when stable).

    The sample is on the pan when the carriage is over it and the rails are lowered (the pan is
    flush with the sandpaper). The scale weighs the sample alone (assumed: the text does not say how
    the fixture's weight is kept off the pan); the reading is the model's sample mass with the
    scale's resolution and repeatability (:class:`lft_twin.plant.sensors.Scale`).
    """

    name = "scale"
    requires = ("scale", "sample")

    def __init__(self, ctx: PlantContext, rate_hz: float, *, scale, pan_x_m: tuple[float, float]):
        super().__init__(ctx, rate_hz)
        self.scale = scale
        self.pan_x_m = pan_x_m
        ix = ctx.scene.index
        self._body = ix.sample_body
        self._lift_q = int(ctx.model.jnt_qposadr[ix.lift_joint]) if ix.lift_joint >= 0 else -1
        self.state = ScaleState()

    def update(self, t_s: float) -> None:
        d = self.ctx.data
        x = float(d.xpos[self._body, 0])
        lowered = self._lift_q < 0 or float(d.qpos[self._lift_q]) < 1e-3
        on_pan = self.pan_x_m[0] <= x <= self.pan_x_m[1] and lowered
        if not on_pan:
            self.state.on_pan_since_s = -1.0
            return
        if self.state.on_pan_since_s < 0:
            self.state.on_pan_since_s = t_s
        if t_s - self.state.last_line_s < SCALE_LINE_PERIOD_S - 1e-12:
            return
        self.state.last_line_s = t_s
        settled = self.scale.settled(t_s - self.state.on_pan_since_s)
        mass_g = float(self.ctx.model.body_mass[self._body]) * 1e3
        self.ctx.daq.serial[ch.SERIAL_SCALE] = self.scale.read_line(mass_g, settled)
