"""Fast-forward fidelity: quasi-steady jumps through steady sliding, travel and static holds.

During constant-velocity sliding, once the transients have settled, nothing fast changes: the
normal load, the pitch, the pressure field and the friction are at their equilibrium for the
current wear state and temperature, and only slow states move (wear depths, temperatures, sample
mass, sliding distance). ``[scene] fidelity = "fast_forward"`` exploits this with *projective
integration* (Gear and Kevrekidis 2003): the full dynamics run for a short **burst** (which relaxes
the fast states onto their equilibrium and measures the slow states' rates there: wear rate per
node, friction power, sliding speed), then the slow states are advanced with those rates over a
**jump** of up to ``max_jump_s`` while the rig is carried along the track rigidly (every body
shifted by the reference travel, the servo's reference index advanced, the controller's and the
plant components' states held). Thermal states are advanced exactly (the two-node model is linear:
``expm(A T)`` for a jump of length T at the burst's mean power).

Full dynamics are kept wherever something changes fast: the start of every sequence step and move
(for ``settle_s`` after it), the drive's acceleration and deceleration (jumps never reach into the
reference's ramps), load changes, the sample crossing the edge of an abrasive region, and any
state where the rig is not quiet. Static holds (loading, the scale's settle time, the guides
moving) are jumped in steps of ``hold_jump_s`` once the rig is quiet; a sequence timer that expires
inside a hold jump is seen at the next controller loop after it, so a step may start up to
``hold_jump_s`` late (time-keeping only: no slow state is integrated wrongly by it).

Every jump is a whole number of the loop's schedule period (the least common multiple of all the
component, controller and logging periods) so that every periodic update keeps its phase.

The error this costs is on the books: ``lft-twin convergence SCENARIO --families fidelity``
compares it with full dynamics on mean COF, mass loss per run, wear profile and peak temperature.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from lft_twin.contact.kernel import SC_FT, SC_N_CONTACT, SC_V_SLIP
from lft_twin.controllers.daq import AO_REGULATOR
from lft_twin.errors import check_range

#: Choices of ``[scene] fidelity``.
FIDELITIES = ("full", "fast_forward")
#: A hold is at rest when, from one controller loop to the next, the regulator command moves by
#: less than 1 mV, the regulator and chamber pressures by less than 1 Pa and the guides' pressure
#: fraction by less than 1e-5 (assumed: the DAC's step is 0.3 mV, the PID hunting moves the
#: chamber by hundreds of Pa per loop; a chain still settling moves by more).
HOLD_REST_TOLERANCE = np.array([1e-3, 1.0, 1.0, 1e-5])


@dataclass(frozen=True)
class FastForwardParams:
    """Settings of the fast-forward fidelity.

    Attributes
    ----------
    max_jump_s : float
        Longest jump, s, ``(0, 60]``. Default 20 s: the distance cap ``max_jump_m`` then limits
        every slide of Table 3-3, the slowest (5 mm/s) included, and the time cap only travel and
        holds. Measured at B, 0.1 MPa, 5 mm/s with the default 0.1 s windows: jumps of 2, 5, 10
        and 20 s give the mass loss per run within 0.07, 0.12, 0.43 and 0.28 % of full dynamics;
        over the corners and the centre of Table 3-3 (``lft-twin fidelity``) 20 s gives at worst
        0.40 % on the mass loss and 0.24 % on the wear profile (5 s: 0.18 and 0.13 %) and halves
        the integrated steps at 5 mm/s. The thermal advance itself is exact for a constant power.
    max_jump_m : float
        Longest sliding distance per jump while the sample is in contact, m, ``(0, 0.5]``. Default
        0.1 m (assumed: four sample lengths, 5 % of a run, over which the wear field and the
        temperature move by a few percent of their run totals; measured: 0.1 m and 0.05 m jumps
        give the same QoIs to 0.1 %; 0.2 m saves an eighth of the integrated steps at 100 mm/s and
        none at 5 mm/s, and raises the worst peak-temperature error over the Table 3-3 corners from
        0.49 to 0.62 %).
    burst_s : float
        Full dynamics over which the rates are averaged between two jumps, s, ``[0.004, 1]``.
        Default 0.1 s: about one period of the normal-load hunting (9 Hz, +-0.8 N, the seal's
        stick-slip under the PI loop), so that each window averages over a whole cycle of it
        (measured: 40 ms windows scattered the mass loss per run by up to 2 % at 5 mm/s).
    settle_s : float
        Full dynamics after any change of sequence step, move or output before the first jump, s,
        ``[0.05, 10]``. Default 0.2 s (assumed: several closed-loop normal-load time constants of
        about 50 ms and the friction memory 0.5 mm / 5 mm/s = 0.1 s; the window checks below catch
        a state that has not settled by then).
    relax_s : float
        Full dynamics after each jump before the rates are averaged again, s, ``[0, 1]``. Default
        0.06 s (assumed: the wear of a long jump moves the pressure field a little; the fixture's
        pitch and the normal load settle onto it within a few of their time constants of 10 to
        20 ms before the next window measures the rates).
    rate_tolerance : float
        A jump is made only when the slow states' rates (total wear rate, friction power) of the
        window agree with those of the window before to this fraction, 1, ``(0, 1]``. Default 0.05
        (assumed: above the window-to-window scatter of the normal-load hunting, about 1 % at
        100 mm/s and 4 % at 10 mm/s; the run-in of a sharp corner at low speed swings by 10x and is
        integrated in full).
    max_variation : float
        Sliding counts as steady only when the sample's slip speed and its friction force vary over
        the window by less than this coefficient of variation (standard deviation over mean), 1,
        ``(0, 1]``. Default 0.05 (assumed: the normal-load hunting moves the friction force by
        about 0.5 %; a stick-slip limit cycle moves it by tens of percent and is integrated in full,
        since its mean rates are not those of any one window).
    hold_jump_s : float
        Jump during a static hold, s, ``(0, 5]``. Default 0.1 s (assumed: the longest a sequence
        step may start late; the sequence's timers are 0.5 to 2 s).
    quiet_speed_m_per_s : float
        A static hold is quiet when no joint moves faster than this, m/s (rad/s), ``(0, 1]``.
        Default 2e-3 (assumed: above the normal-load hunting of about +-1 N at 8 Hz on a bed of
        about 4e5 N/m, some 1e-4 m/s, below any real motion of the rig).
    """

    max_jump_s: float = 20.0
    max_jump_m: float = 0.1
    burst_s: float = 0.1
    settle_s: float = 0.2
    relax_s: float = 0.06
    rate_tolerance: float = 0.05
    max_variation: float = 0.05
    hold_jump_s: float = 0.1
    quiet_speed_m_per_s: float = 2e-3

    def __post_init__(self):
        check_range("max_jump_s", self.max_jump_s, 0.0, 60.0, unit="s", lo_open=True)
        check_range("max_jump_m", self.max_jump_m, 0.0, 0.5, unit="m", lo_open=True)
        check_range("burst_s", self.burst_s, 0.004, 1.0, unit="s")
        check_range("settle_s", self.settle_s, 0.05, 10.0, unit="s")
        check_range("relax_s", self.relax_s, 0.0, 1.0, unit="s")
        check_range("rate_tolerance", self.rate_tolerance, 0.0, 1.0, lo_open=True)
        check_range("max_variation", self.max_variation, 0.0, 1.0, lo_open=True)
        check_range("hold_jump_s", self.hold_jump_s, 0.0, 5.0, unit="s", lo_open=True)
        check_range("quiet_speed_m_per_s", self.quiet_speed_m_per_s, 0.0, 1.0, unit="m/s", lo_open=True)


@dataclass
class FastForwardState:
    """What the fast-forward keeps between ticks (one place).

    Attributes
    ----------
    regime : tuple
        Sequence state, reference move and digital outputs at the last tick; a change restarts
        the settle time.
    since_k : int
        Physics step at which the current regime began.
    window_k : int
        Physics step at which the slow-rate averaging window opened (-1: no window open).
    relax_until_k : int
        No window opens before this physics step (the relaxation after a jump).
    last_rates : tuple or None
        The slow states' rates of the previous window (None after a regime change).
    window_stats : ndarray, shape (5,)
        Over the window's controller loops: count, sum and sum of squares of the slip speed (m/s)
        and of the friction force (N).
    cruise_idle_until_k : int
        No jump is planned before this physics step: the end of a cruise in which no jump fits
        before the deceleration ramp any more (set when the room first runs out, so the rest of
        that cruise is not re-examined every loop).
    n_jumps : int
        Jumps made so far.
    jumped_steps : int
        Physics steps skipped by jumps.
    """

    regime: tuple = ()
    since_k: int = 0
    window_k: int = -1
    relax_until_k: int = 0
    last_rates: tuple | None = None
    window_stats: np.ndarray = field(default_factory=lambda: np.zeros(5))
    cruise_idle_until_k: int = 0
    n_jumps: int = 0
    jumped_steps: int = 0


class FastForward:
    """Decides when to jump and carries the rig through a jump (used by :class:`lft_twin.sim.Simulation`).

    Parameters
    ----------
    sim : lft_twin.sim.Simulation
        The built simulation (its model, data, kernel arrays, controller and components).
    params : FastForwardParams
    schedule_steps : int
        Every jump is a multiple of this many physics steps (the loop's schedule period).
    """

    def __init__(self, sim, params: FastForwardParams, schedule_steps: int):
        self.sim = sim
        self.p = params
        dt = sim.dt_s
        self.dt_s = dt
        self.unit = max(int(schedule_steps), 1)
        self.burst_steps = self._whole(params.burst_s)
        self.settle_steps = max(int(math.ceil(params.settle_s / dt)), self.burst_steps)
        self.relax_steps = int(math.ceil(params.relax_s / dt))
        self.hold_steps = self._whole(params.hold_jump_s)
        m, ix = sim.model, sim.scene.index
        drive = ix.nut_joint if ix.nut_joint >= 0 else ix.arm_joint
        self._drive_q = int(m.jnt_qposadr[drive]) if drive >= 0 else -1
        self._slow = [c for c in sim.components if hasattr(c, "advance")]
        self._wear = sim.wear
        self._daq = sim.daq
        self._qvel = sim.data.qvel
        self._scal = sim.arrays["scal"]
        self._cruise_cache: tuple = (None, 0, -1, 0.0)  # (ref array, start, end, speed)
        self._last_signature: np.ndarray | None = None  # plant signature at the previous loop
        self.state = FastForwardState()

    def _whole(self, seconds: float) -> int:
        """``seconds`` as a whole number (at least one) of schedule periods, in physics steps."""
        return max(int(round(seconds / (self.dt_s * self.unit))), 1) * self.unit

    # ----------------------------------------------------------------------------------- decide
    def _cruise(self) -> tuple[int, float]:
        """End index of the reference's constant-speed segment the drive is in, and its speed
        (``(-1, 0.0)`` when not cruising)."""
        a = self.sim.arrays
        ref_v = a["ref_vel"]
        i = int(a["ref_i"][0])
        ref, start, end, v = self._cruise_cache
        if ref is not ref_v:
            v_max = float(np.max(np.abs(ref_v))) if ref_v.size else 0.0
            flat = np.flatnonzero(np.abs(np.abs(ref_v) - v_max) <= 1e-9 * max(v_max, 1e-12)) if v_max > 0 else []
            if len(flat):
                start, end, v = int(flat[0]), int(flat[-1]), float(ref_v[flat[0]])
            else:
                start, end, v = 0, -1, 0.0
            self._cruise_cache = (ref_v, start, end, v)
        return (end, v) if start <= i <= end else (-1, 0.0)

    def _regime(self) -> tuple:
        do = self._daq.do
        rec = self.sim.controller.last
        return (getattr(rec, "state", None), id(self.sim.arrays["ref_vel"]), tuple(do.values()) if isinstance(do, dict)
                else tuple(do), round(getattr(rec, "setpoint_n", 0.0), 9))

    def _open_window(self, k: int) -> None:
        for c in self._slow:
            c.open_window()
        self.state.window_k = k
        self.state.window_stats[:] = 0.0

    def _steady_sliding(self) -> bool:
        """Whether the window's slip speed and friction force varied less than ``max_variation``."""
        n, sv, sv2, sf, sf2 = self.state.window_stats
        lim = self.p.max_variation
        for s1, s2 in ((sv, sv2), (sf, sf2)):
            mean = s1 / n
            var = max(s2 / n - mean * mean, 0.0)
            if math.sqrt(var) > lim * abs(mean):
                return False
        return True

    def plan(self, k: int) -> int:
        """Physics steps to jump now (0: keep integrating), called at controller-loop steps ``k``."""
        st = self.state
        regime = self._regime()
        if regime != st.regime:
            st.regime, st.since_k, st.last_rates = regime, k, None
            st.cruise_idle_until_k = 0
            self._open_window(k)  # nothing of the previous regime is averaged into this one
            st.window_k = -1
            return 0
        if k - st.since_k < self.settle_steps:
            return 0
        end, v = self._cruise() if self._drive_q >= 0 else (-1, 0.0)
        if end < 0 or v == 0.0:
            return self._plan_hold()
        return self._plan_cruise(k, end, v)

    def _plant_signature(self) -> np.ndarray:
        """The plant states outside MuJoCo that a hold must not freeze while they move: the
        regulator command (V), the regulator and chamber pressures (Pa), the guides' pressure
        fraction (1)."""
        sim = self.sim
        chain = sim.pneumatic.state
        lift = next((c.state.fraction for c in sim.components if c.name == "track-raising cylinders"), 0.0)
        return np.array([sim.daq.ao[AO_REGULATOR], chain.regulator_gauge_pa, chain.chamber_abs_pa, lift])

    def _plan_hold(self) -> int:
        """A static hold: jump when the drive is still, no joint moves and the pneumatics, the
        regulator command and the guides are at rest (nothing slides, so no wear; the temperature
        cools at the power averaged since the last jump, about zero)."""
        a = self.sim.arrays
        sig, last = self._plant_signature(), self._last_signature
        self._last_signature = sig
        moving = self._drive_q >= 0 and int(a["ref_i"][0]) < len(a["ref_vel"]) - 1
        if moving or float(np.max(np.abs(self._qvel))) > self.p.quiet_speed_m_per_s:
            return 0
        if last is None or np.any(np.abs(sig - last) > HOLD_REST_TOLERANCE):
            return 0
        return self.hold_steps

    def _plan_cruise(self, k: int, end: int, v: float) -> int:
        """Constant-speed travel or sliding: relax, average the rates over a window, check them
        against the previous window and the sliding for steadiness, then jump short of the ramp."""
        st = self.state
        if k < st.relax_until_k or k < st.cruise_idle_until_k:
            return 0
        if st.window_k < 0:  # settled (or relaxed after a jump): average the rates from here on
            self._open_window(k)
            return 0
        scal = self._scal
        vs, f = scal[SC_V_SLIP], scal[SC_FT]
        ws = st.window_stats
        ws[0] += 1.0
        ws[1] += vs
        ws[2] += vs * vs
        ws[3] += f
        ws[4] += f * f
        if k - st.window_k < self.burst_steps:
            return 0
        rates = tuple(c.window_rate() for c in self._slow)
        last, st.last_rates = st.last_rates, rates
        tol = self.p.rate_tolerance
        if last is None or any(abs(a - b) > tol * max(abs(a), abs(b)) for a, b in zip(rates, last)):
            self._open_window(k)  # not steady yet: measure once more
            return 0
        contact = self._in_contact()
        if contact and not self._steady_sliding():
            self._open_window(k)  # stick-slip or a transient: no quasi-steady state to jump on
            return 0
        i = int(self.sim.arrays["ref_i"][0])
        room = end - i - self.burst_steps - self.relax_steps  # never jump into the deceleration ramp
        if room < self.unit:  # and the room only shrinks: no jump in the rest of this cruise
            st.cruise_idle_until_k = k + (end - i) + 1
            return 0
        cap_s = min(self.p.max_jump_s, self.p.max_jump_m / abs(v)) if contact else self.p.max_jump_s
        n = min(int(cap_s / self.dt_s), room) // self.unit * self.unit
        if n > 0 and self._wear is not None:  # stop short of the next abrasive-region edge
            edge_steps = self._wear.distance_to_edge_m(v) / (abs(v) * self.dt_s)
            n = min(n, int(min(edge_steps, n))) // self.unit * self.unit
            if n > 0 and not self._wear.same_regions_after(v * n * self.dt_s):
                n = 0
        return max(n, 0)

    def _in_contact(self) -> bool:
        return self._scal[SC_N_CONTACT] > 0

    # ------------------------------------------------------------------------------------- jump
    def jump(self, k: int, n: int) -> None:
        """Carry the rig ``n`` physics steps forward from step ``k``: shift it along the reference,
        advance the slow states at the window's mean rates, and open a new window."""
        sim, dt = self.sim, self.dt_s
        m, d, a = sim.model, sim.data, sim.arrays
        duration = n * dt
        t_end = (k + n) * dt
        if self._drive_q >= 0:
            ref_pos = a["ref_pos"]
            last = len(ref_pos) - 1
            i = min(int(a["ref_i"][0]), last)
            if i < last:  # cruising: carried along the reference (a hold stays where it is)
                j = min(i + n, last)
                d.qpos[self._drive_q] += float(ref_pos[j] - ref_pos[i])
                a["ref_i"][0] = j
        d.time += duration
        mujoco.mj_kinematics(m, d)
        for c in self._slow:
            c.advance(t_end, duration)
        self.state.n_jumps += 1
        self.state.jumped_steps += n
        self._open_window(k + n)  # what is averaged next starts after the jump
        self.state.window_k = -1  # and a cruise's next window opens after the relaxation
        self.state.relax_until_k = k + n + self.relax_steps
