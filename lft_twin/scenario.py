"""Scenario files: what one twin run does, read from TOML and resolved to SI dataclasses.

A scenario file names the parts of the scene, overrides part parameters, and sets the sample, the
test (load, speeds, runs), the contact patch and its laws, the controller program and the rates of
the co-simulation components. :func:`load_scenario` reads a file (or a packaged scenario by name),
:func:`scenario_from_dict` resolves an already-parsed dict (campaigns); both return a frozen
:class:`Scenario` whose numbers are all SI and whose :meth:`Scenario.to_dict` is what a run stores.

Units. Every quantity key carries its unit as a suffix; the accepted spellings and their factors to
SI are in :data:`UNIT_SPELLINGS`:

=========== ==================================
time        ``_s``, ``_ms``
length      ``_m``, ``_mm``
speed       ``_m_per_s``, ``_mm_per_s``
pressure    ``_pa``, ``_kpa``, ``_mpa``
force       ``_n``
frequency   ``_hz``, ``_khz``
temperature ``_c`` (degC)
=========== ==================================

A quantity key without a unit (``sliding_speed = 0.1``), an unknown key, two spellings of one
quantity, a value out of range and a physically impossible request (a load above the cylinder or
the load cell, a speed above the drive, a sample thicker than the fixture, a rate whose period is
not a whole number of timesteps, a program whose parts are missing) raise :class:`ScenarioError`,
whose one-line message reads::

    <file>: [<section>] <key> = <value>: <reason>; allowed <range with unit or valid choices>

Part parameter tables (``[parts.<name>]``), friction and wear law parameter tables take the field
names of the part / law dataclasses exactly (those names already carry their SI unit).

File layout::

    [scenario]  name, description, seed
    [scene]     parts, timestep_{s,ms}, fidelity ("full" or "fast_forward"), loop ("compiled" or "readable"),
                fast_forward_max_jump_*, fast_forward_max_slide_*, fast_forward_burst_*,
                fast_forward_settle_*, fast_forward_relax_*, fast_forward_hold_jump_*,
                fast_forward_rate_tolerance (lft_twin.fast_forward)
    [parts.<name>]            fields of that part's parameter dataclass (drive: screw = "compliant")
    [sample]    compound, length_*, width_*, thickness_*, edge_radius_*
    [test]      nominal_pressure_{pa,kpa,mpa} or normal_load_n, sliding_speed_*, travel_speed_*,
                n_runin_runs, n_measured_runs, steady_window_trim, ambient_temp_c
    [contact]   nx, ny, friction_law, wear_law, friction_v_reg_*
    [contact.friction_params], [contact.wear_params]
    [controller] program, daq_rate_*, jitter_*, pid_file, duration_*
    [[controller.load_step]]  t_{s,ms}, setpoint_n
    [rates]     pneumatics_*, friction_*, wear_*, thermal_*, pose_*, patch_* (Hz or kHz)
    [pneumatics.regulator], [pneumatics.cylinder]   fields of RegulatorParams / CylinderParams
"""
from __future__ import annotations

import dataclasses
import inspect
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any

from lft_twin.errors import LftTwinError, ParameterError, check_range, out_of_range
from lft_twin.fast_forward import FIDELITIES, FastForwardParams

#: Values of ``[scene] loop``: the compiled co-simulation loop (default) or the readable one.
LOOPS = ("compiled", "readable")
from lft_twin.plant.pneumatics import PneumaticParams
from lft_twin.laws.friction import FRICTION_LAWS, make_friction_law
from lft_twin.laws.wear import WEAR_LAWS, make_wear_law
from lft_twin.material import available_materials, load_material
from lft_twin.models.parts import DEFAULT_PARAMS, FIXTURES, PART_ORDER, PARTS, SampleParams
from lft_twin.scene import SceneError, check_parts

__all__ = ["ScenarioError", "SceneConfig", "SampleConfig", "TestConfig", "ContactConfig", "ControllerConfig",
           "RatesConfig", "Scenario", "load_scenario", "scenario_from_dict", "packaged_scenarios",
           "UNIT_SPELLINGS", "PROGRAMS", "SECTIONS"]


class ScenarioError(LftTwinError):
    """A scenario file or dict that cannot be run.

    The message is one line, ``"<file>: [<section>] <key> = <value!r>: <reason>; allowed <range>"``
    (TOML syntax errors: ``"<file>: line <n>: ..."``). The parts are kept as attributes.

    Attributes
    ----------
    source, section, key : str or None
        File (or ``"<dict>"``), TOML section and key that are wrong.
    value : object
        The value as written in the file.
    """

    def __init__(self, message: str, *, source: str | None = None, section: str | None = None,
                 key: str | None = None, value: Any = None) -> None:
        super().__init__(" ".join(str(message).split()))  # one line, whatever the pieces held
        self.source = source
        self.section = section
        self.key = key
        self.value = value


# --------------------------------------------------------------------------------------------------
# Units
# --------------------------------------------------------------------------------------------------

#: Quantity kind -> accepted suffixes as (suffix, multiplier, divisor, unit label); SI first.
#: Submultiples divide by an exact integer (0.5 ms -> 0.5 / 1000 = 5e-4 s, correctly rounded).
UNIT_SPELLINGS: dict[str, tuple[tuple[str, float, float, str], ...]] = {
    "time": (("_s", 1.0, 1.0, "s"), ("_ms", 1.0, 1000.0, "ms")),
    "length": (("_m", 1.0, 1.0, "m"), ("_mm", 1.0, 1000.0, "mm")),
    "speed": (("_m_per_s", 1.0, 1.0, "m/s"), ("_mm_per_s", 1.0, 1000.0, "mm/s")),
    "pressure": (("_pa", 1.0, 1.0, "Pa"), ("_kpa", 1.0e3, 1.0, "kPa"), ("_mpa", 1.0e6, 1.0, "MPa")),
    "force": (("_n", 1.0, 1.0, "N"),),
    "frequency": (("_hz", 1.0, 1.0, "Hz"), ("_khz", 1.0e3, 1.0, "kHz")),
    "temperature": (("_c", 1.0, 1.0, "degC"),),
}

#: Programs of the controller side.
PROGRAMS = ("sequence", "load_steps")

_MISSING = type("_Missing", (), {"__repr__": lambda self: "<missing>"})()


@dataclass(frozen=True)
class _Val:
    """One value read from a table: the key and value as written, and the value in SI."""

    key: str
    raw: Any
    si: Any
    mul: float = 1.0
    div: float = 1.0
    label: str = ""


@dataclass(frozen=True)
class _Schema:
    """Keys of one section: quantities (base name -> kind) and plain keys."""

    quantities: Mapping[str, str]
    plain: tuple[str, ...] = ()

    def si_name(self, base: str) -> str:
        return base + UNIT_SPELLINGS[self.quantities[base]][0][0]

    def valid_keys(self) -> str:
        out = list(self.plain)
        for base, kind in self.quantities.items():
            sp = UNIT_SPELLINGS[kind]
            out.append(base + sp[0][0] + "".join("|" + s[0] for s in sp[1:]))
        return ", ".join(out)


_SCHEMAS: dict[str, _Schema] = {
    "scenario": _Schema({}, ("name", "description", "seed")),
    "scene": _Schema({"timestep": "time", "fast_forward_max_jump": "time", "fast_forward_max_slide": "length",
                      "fast_forward_burst": "time", "fast_forward_settle": "time", "fast_forward_hold_jump": "time",
                      "fast_forward_relax": "time"},
                     ("parts", "fidelity", "loop", "fast_forward_rate_tolerance")),
    "sample": _Schema({"length": "length", "width": "length", "thickness": "length", "edge_radius": "length"},
                      ("compound",)),
    "test": _Schema({"nominal_pressure": "pressure", "normal_load": "force", "sliding_speed": "speed",
                     "travel_speed": "speed", "ambient_temp": "temperature"},
                    ("n_runin_runs", "n_measured_runs", "steady_window_trim")),
    "contact": _Schema({"friction_v_reg": "speed"},
                       ("nx", "ny", "friction_law", "wear_law", "friction_params", "wear_params")),
    "controller": _Schema({"daq_rate": "frequency", "jitter": "time", "duration": "time"},
                          ("program", "pid_file", "load_step")),
    "controller.load_step": _Schema({"t": "time", "setpoint": "force"}),
    "rates": _Schema({"pneumatics": "frequency", "friction": "frequency", "wear": "frequency",
                      "thermal": "frequency", "pose": "frequency", "patch": "frequency"}),
}

#: Top-level sections of a scenario file.
SECTIONS = ("scenario", "scene", "parts", "sample", "test", "contact", "controller", "rates", "pneumatics")


def _fmt(x: float) -> str:
    """A number for messages (short, exact enough to act on)."""
    return f"{x:.6g}"


def _range_text(lo, hi, unit: str, lo_open=False, hi_open=False, v: _Val | None = None) -> str:
    """``[lo, hi] unit`` (and the same range in the spelling the user wrote, when it is not SI)."""
    def one(a, b, u):
        lo_s = "-inf" if a is None else _fmt(a)
        hi_s = "inf" if b is None else _fmt(b)
        lb = "(" if lo_open or a is None else "["
        rb = ")" if hi_open or b is None else "]"
        return f"{lb}{lo_s}, {hi_s}{rb}{(' ' + u) if u else ''}"

    text = one(lo, hi, unit)
    if v is not None and (v.mul != 1.0 or v.div != 1.0):
        f = v.mul / v.div
        text += " = " + one(None if lo is None else lo / f, None if hi is None else hi / f, v.label)
    return text


class _Reader:
    """Reads the tables of one source and raises :class:`ScenarioError` that name it."""

    def __init__(self, source: str):
        self.source = source

    # -- errors ----------------------------------------------------------------------------------
    def error(self, section: str, key: str, value: Any, reason: str, allowed: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: [{section}] {key} = {value!r}: {reason}; allowed {allowed}",
                             source=self.source, section=section, key=key, value=value)

    def section_error(self, section: str, reason: str, allowed: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: [{section}]: {reason}; allowed {allowed}",
                             source=self.source, section=section)

    def check(self, section: str, v: _Val, lo, hi, unit: str = "", *, lo_open=False, hi_open=False,
              reason: str = "outside the allowed range") -> float:
        """Range-check ``v.si`` (SI bounds) and return it."""
        x = v.si
        if out_of_range(x, lo, hi, lo_open=lo_open, hi_open=hi_open):
            si = "" if (v.mul == 1.0 and v.div == 1.0) else f" (= {_fmt(x)} {unit} in SI)"
            raise self.error(section, v.key, v.raw, reason + si,
                             _range_text(lo, hi, unit, lo_open, hi_open, v))
        return x

    # -- tables ----------------------------------------------------------------------------------
    def table(self, d: Mapping, section: str) -> Mapping:
        """Sub-table ``section`` of ``d`` (empty if absent); refuse a non-table."""
        name = section.rsplit(".", 1)[-1]
        t = d.get(name, {})
        if not isinstance(t, Mapping):
            parent = section.rsplit(".", 1)[0] if "." in section else None
            raise self.error(parent or section, name, t, f"[{section}] must be a table",
                             f"a table [{section}] with keys {_SCHEMAS[section].valid_keys()}"
                             if section in _SCHEMAS else f"a table [{section}]")
        return t

    def read(self, t: Mapping, section: str, schema_name: str | None = None) -> dict[str, _Val]:
        """Parse the keys of table ``t`` with the schema of ``section``.

        Returns a dict field -> :class:`_Val`, the field of a quantity being its SI spelling
        (``sliding_speed_m_per_s``), of a plain key the key itself.
        """
        schema = _SCHEMAS[schema_name or section]
        spellings = {}
        for base, kind in schema.quantities.items():
            for suffix, mul, div, label in UNIT_SPELLINGS[kind]:
                spellings[base + suffix] = (base, mul, div, label)
        out: dict[str, _Val] = {}
        for key, raw in t.items():
            if key in schema.plain:
                out[key] = _Val(key, raw, raw)
                continue
            if key in spellings:
                base, mul, div, label = spellings[key]
                fname = schema.si_name(base)
                if fname in out:
                    raise self.error(section, key, raw,
                                     f"{base} is given twice, as {out[fname].key} = {out[fname].raw!r} and as {key}",
                                     f"one spelling of {base}: {self._spellings(schema, base)}")
                x = self.number(section, key, raw, self._spellings(schema, base))
                out[fname] = _Val(key, raw, x * mul / div, mul, div, label)
                continue
            base = next((b for b in schema.quantities if key == b or key.startswith(b + "_")), None)
            if base is not None:
                what = "missing unit" if key == base else "unknown unit"
                raise self.error(section, key, raw, f"{what} for {base} ({schema.quantities[base]})",
                                 f"spellings {self._spellings(schema, base)}")
            raise self.error(section, key, raw, f"unknown key in [{section}]",
                             f"keys {schema.valid_keys()}")
        return out

    @staticmethod
    def _spellings(schema: _Schema, base: str) -> str:
        return ", ".join(base + s[0] for s in UNIT_SPELLINGS[schema.quantities[base]])

    def number(self, section: str, key: str, raw: Any, allowed: str = "a number") -> float:
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise self.error(section, key, raw, "not a number", allowed)
        return float(raw)

    def integer(self, section: str, key: str, raw: Any, lo: int, hi: int | None) -> int:
        if isinstance(raw, bool) or not isinstance(raw, (int, float)) or (
                isinstance(raw, float) and not raw.is_integer()):
            raise self.error(section, key, raw, "not a whole number", _range_text(lo, hi, ""))
        n = int(raw)
        if n < lo or (hi is not None and n > hi):
            raise self.error(section, key, raw, "outside the allowed range", _range_text(lo, hi, ""))
        return n

    def string(self, section: str, key: str, raw: Any, allowed: str) -> str:
        if not isinstance(raw, str):
            raise self.error(section, key, raw, "not a string", allowed)
        return raw


# --------------------------------------------------------------------------------------------------
# Resolved dataclasses
# --------------------------------------------------------------------------------------------------

#: Ranges of the scalar config fields: name -> (lo, hi, unit, lo_open, hi_open). One table for the
#: loader's messages and the dataclasses' own ``__post_init__`` checks.
_RANGES: dict[str, tuple] = {
    "timestep_s": (1e-5, 5e-3, "s", False, False),
    "sliding_speed_m_per_s": (0.0, None, "m/s", True, False),  # upper bound: the drive (checked on load)
    "travel_speed_m_per_s": (0.0, None, "m/s", True, False),
    "steady_window_trim": (0.0, 0.45, "", False, False),
    "ambient_temp_c": (-40.0, 80.0, "degC", False, False),
    "friction_v_reg_m_per_s": (0.0, 0.01, "m/s", True, False),
    "daq_rate_hz": (1.0, 1.0e5, "Hz", False, False),
    "duration_s": (0.0, 1.0e5, "s", False, False),
    "rate_hz": (0.0, None, "Hz", True, False),
}


def _post_check(obj, names) -> None:
    for n in names:
        key = "rate_hz" if n.endswith("_hz") and n != "daq_rate_hz" else n
        lo, hi, unit, lo_open, hi_open = _RANGES[key]
        check_range(n, getattr(obj, n), lo, hi, unit=unit, lo_open=lo_open, hi_open=hi_open)


@dataclass(frozen=True)
class SceneConfig:
    """The scene: which parts, their parameters and the physics timestep.

    Attributes
    ----------
    parts : tuple of str
        Part names in attachment order (:data:`lft_twin.models.parts.PART_ORDER`), validated with
        :func:`lft_twin.scene.check_parts` (known, each once, one fixture, requirements present).
        Required, no default: a scenario says what it builds.
    timestep_s : float
        Physics timestep, s, ``[1e-5, 5e-3]``. Default 5e-4 s, the scene builder's default
        (assumed: resolves the carriage-on-friction-cell mode with implicitfast integration).
        Every component rate must make a period that is a whole number of timesteps.
    fidelity : {"full", "fast_forward"}
        "full" (default) integrates every step; "fast_forward" jumps through steady sliding,
        travel and quiet holds (:mod:`lft_twin.fast_forward`), with its settings ``fast_forward``.
    fast_forward : FastForwardParams
        Settings of the fast-forward fidelity (defaults and sources in the dataclass).
    loop : {"compiled", "readable"}
        "compiled" (default) runs the co-simulation loop's quiet stretches in one compiled call
        (:mod:`lft_twin.compiled_loop`, the same numbers bit for bit); "readable" steps every
        controller loop and component from Python (the reference, for debugging and for tests).
    part_params : dict of str to dataclass
        Part name -> frozen parameter dataclass of that part, for every part in the scene:
        :data:`lft_twin.models.parts.DEFAULT_PARAMS` (sources in each dataclass) overridden by the
        ``[parts.<name>]`` tables; the sample's entry is :meth:`SampleConfig.params`.
    """

    parts: tuple[str, ...]
    timestep_s: float = 5e-4
    part_params: dict = field(default_factory=dict, hash=False)
    fidelity: str = "full"
    fast_forward: FastForwardParams = field(default_factory=FastForwardParams)
    loop: str = "compiled"

    def __post_init__(self):
        object.__setattr__(self, "parts", tuple(self.parts))
        object.__setattr__(self, "part_params", dict(self.part_params))
        _post_check(self, ("timestep_s",))

    def has(self, part: str) -> bool:
        """Whether ``part`` is in the scene."""
        return part in self.parts

    @property
    def fixture(self) -> str | None:
        """The fixture part in the scene, or None."""
        return next((p for p in self.parts if p in FIXTURES), None)


_SAMPLE_DEFAULT = SampleParams()


@dataclass(frozen=True)
class SampleConfig:
    """The rubber sample.

    Attributes
    ----------
    compound : str
        Compound name, one of :func:`lft_twin.material.available_materials`. Default
        ``"compound_A"`` (sample A of the LFT DOE, Table 3-3).
    length_m, width_m : float
        Size along and across the sliding direction, m, each ``[0.005, 0.1]``. Default 1 in
        (25.4 mm, the rectangular LFT sample, 3.2.5).
    thickness_m : float
        Thickness, m, ``[0.001, 0.05]`` and at most the fixture's ``max_sample_thickness_m``.
        Default 0.314 in (7.98 mm, 3.2.5).
    edge_radius_m : float
        Radius of the rounded leading/trailing edges, m, ``[0, min(thickness, length / 2)]``.
        Default 0 (sharp; 3.2.4 fix 3 uses a rounded sample).

    The geometry checks are :class:`lft_twin.models.parts.SampleParams`' own.
    """

    compound: str = "compound_A"
    length_m: float = _SAMPLE_DEFAULT.length_m
    width_m: float = _SAMPLE_DEFAULT.width_m
    thickness_m: float = _SAMPLE_DEFAULT.thickness_m
    edge_radius_m: float = _SAMPLE_DEFAULT.edge_radius_m

    def __post_init__(self):
        self.params()  # SampleParams' range checks

    def params(self) -> SampleParams:
        """The sample part's parameters."""
        return SampleParams(length_m=self.length_m, width_m=self.width_m, thickness_m=self.thickness_m,
                            edge_radius_m=self.edge_radius_m)

    @property
    def area_m2(self) -> float:
        """Nominal contact area, m^2."""
        return self.length_m * self.width_m


@dataclass(frozen=True)
class TestConfig:
    """The test: normal load, speeds, number of runs.

    Attributes
    ----------
    normal_load_n : float
        Normal load setpoint, N, ``(0, min(cylinder 900 N, normal load cell 500 N)]``. Given as
        ``normal_load_n`` or derived from ``nominal_pressure_*`` times the sample area (not both).
        Default from 0.2 MPa (the middle of the LFT DOE, Table 3-3): 129.03 N on 25.4 x 25.4 mm.
    nominal_pressure_pa : float
        Nominal contact pressure ``normal_load_n / area``, Pa (the other of the pair, derived).
    sliding_speed_m_per_s : float
        Carriage speed of a measured run, m/s, ``(0, 2.083]``: the drive limit
        :attr:`lft_twin.plant.servo_drive.ServoParams.max_speed_m_per_s` (5000 rpm x 25 mm lead;
        REFERENCE: rated range 1.28 m/s, drive limit 2.08 m/s). Default 0.1 m/s (100 mm/s, the
        fastest DOE speed, Table 3-3).
    travel_speed_m_per_s : float
        Speed of the return and scale moves, m/s, ``(0, 2.083]``. Default 0.5 m/s (assumed: the
        text gives no value; well inside the rated 1.28 m/s).
    n_runin_runs : int
        Run-in runs before the measured ones, ``>= 0``. Default 5 (3.2.5: "the sample is run 5
        times to remove the sharp leading corner").
    n_measured_runs : int
        Measured runs, ``>= 1``. Default 2 (assumed: the rig loops until a digital input; the twin
        needs a finite count, two show run-to-run heating).
    steady_window_trim : float
        Fraction of the run distance trimmed at each end for the steady-state window, 1,
        ``[0, 0.45]``. Default 0.1 (assumed: drops the start-up and stopping transients).
    ambient_temp_c : float
        Ambient (and initial sample) temperature, degC, ``[-40, 80]``. Default 23 degC (assumed:
        the ISO 23529 standard laboratory temperature for rubber testing).
    """

    __test__ = False  # not a pytest test class despite its name

    normal_load_n: float
    nominal_pressure_pa: float
    sliding_speed_m_per_s: float = 0.1
    travel_speed_m_per_s: float = 0.5
    n_runin_runs: int = 5
    n_measured_runs: int = 2
    steady_window_trim: float = 0.1
    ambient_temp_c: float = 23.0

    def __post_init__(self):
        check_range("normal_load_n", self.normal_load_n, 0.0, None, unit="N", lo_open=True)
        check_range("nominal_pressure_pa", self.nominal_pressure_pa, 0.0, None, unit="Pa", lo_open=True)
        _post_check(self, ("sliding_speed_m_per_s", "travel_speed_m_per_s", "steady_window_trim",
                           "ambient_temp_c"))
        check_range("n_runin_runs", self.n_runin_runs, 0, None)
        check_range("n_measured_runs", self.n_measured_runs, 1, None)

    @property
    def n_total_runs(self) -> int:
        """Run-in plus measured runs."""
        return self.n_runin_runs + self.n_measured_runs


@dataclass(frozen=True)
class ContactConfig:
    """The contact patch and its laws.

    Attributes
    ----------
    nx, ny : int
        Node bed size along and across the sliding direction, ``[2, 200]`` and ``[1, 200]``.
        Default 16 x 16 (assumed: 1.6 mm nodes on the 25.4 mm sample, enough to resolve the
        leading-edge pressure peak at modest cost).
    friction_law : str
        Name in :data:`lft_twin.laws.friction.FRICTION_LAWS`. Default ``"savkoor"`` (eq 5-2).
    friction_params : dict
        Resolved constructor parameters of the friction law: the ``[contact.friction_params]``
        overrides merged over the compound's ``savkoor`` table (law ``savkoor``) or over
        ``{"mu": 1.0}`` (law ``coulomb``, assumed order of dry rubber on sandpaper); checked by
        building the law once.
    wear_law : str
        Name in :data:`lft_twin.laws.wear.WEAR_LAWS` (``"semi_empirical"``, ``"archard"``, or a
        plug-in). Default ``"semi_empirical"`` (eq 5-5, Table 5-2).
    wear_params : dict
        Resolved wear law parameters: ``[contact.wear_params]`` merged over the compound's
        ``wear_semi_empirical`` table (``semi_empirical``) or over ``{"density_kg_m3": <compound
        density>}`` (``archard``); checked by building the law once.
    friction_v_reg_m_per_s : float
        Regularisation speed of the friction direction at sliding reversal/stick, m/s,
        ``(0, 0.01]``. Default 1e-4 m/s (assumed: 50 times below the slowest DOE speed, 5 mm/s,
        so the friction there is the law's; a sliding speed below 10 x this is refused).
    """

    nx: int = 16
    ny: int = 16
    friction_law: str = "savkoor"
    friction_params: dict = field(default_factory=dict, hash=False)
    wear_law: str = "semi_empirical"
    wear_params: dict = field(default_factory=dict, hash=False)
    friction_v_reg_m_per_s: float = 1e-4

    def __post_init__(self):
        object.__setattr__(self, "friction_params", dict(self.friction_params))
        object.__setattr__(self, "wear_params", dict(self.wear_params))
        check_range("nx", self.nx, 2, 200)
        check_range("ny", self.ny, 1, 200)
        _post_check(self, ("friction_v_reg_m_per_s",))


@dataclass(frozen=True)
class ControllerConfig:
    """The control side (Main.vi).

    Attributes
    ----------
    program : str
        ``"sequence"`` (the full test procedure 3.2.5, :mod:`lft_twin.controllers.sequence`) or
        ``"load_steps"`` (the normal-load PID follows a setpoint schedule only; for the
        pneumatic-only scene). Default ``"sequence"``.
    daq_rate_hz : float
        Main.vi loop rate, Hz, ``[1, 1e5]`` and a whole number of timesteps per period. Default
        1000 Hz (assumed: the text does not give the loop rate).
    jitter_s : float
        Standard deviation of the loop period jitter, s, ``[0, 0.5 / daq_rate_hz]``. Default 0.
    pid_file : str or None
        PID parameter TOML (``[pid]`` table, :meth:`lft_twin.controllers.labview_pid.PidParams.load`),
        resolved relative to the scenario file; None: the packaged default.
    load_steps : tuple of (t_s, setpoint_n)
        Setpoint schedule of ``load_steps``: from ``t_s`` on, the setpoint is ``setpoint_n`` N;
        times strictly increasing from ``>= 0`` and below ``duration_s``, setpoints in
        ``[0, min(900, 500)] N``. Empty for ``sequence``.
    duration_s : float
        Run time of the ``load_steps`` program, s, ``(0, 1e5]``; 0 for ``sequence`` (it ends
        when its runs are done).
    """

    program: str = "sequence"
    daq_rate_hz: float = 500.0
    jitter_s: float = 0.0
    pid_file: str | None = None
    load_steps: tuple[tuple[float, float], ...] = ()
    duration_s: float = 0.0

    def __post_init__(self):
        if self.program not in PROGRAMS:
            raise ParameterError(f"program = {self.program!r} is not one of {PROGRAMS}")
        object.__setattr__(self, "load_steps", tuple((float(t), float(f)) for t, f in self.load_steps))
        _post_check(self, ("daq_rate_hz", "duration_s"))
        check_range("jitter_s", self.jitter_s, 0.0, 0.5 / self.daq_rate_hz, unit="s")


@dataclass(frozen=True)
class RatesConfig:
    """Rates of the co-simulation components, Hz; each period a whole number of timesteps.

    Attributes
    ----------
    pneumatics_hz : float
        Regulator and cylinder model, Hz. Default 500 Hz (assumed: the QBX regulator responds in
        tens of ms, REFERENCE section 1, and the chain integrates its 10 Hz loop exactly; 2 ms
        resolves it).
    friction_hz : float
        Friction-law update of the contact patch, Hz (the node bed itself runs every physics step
        in the kernel). Default 250 Hz (assumed: the friction memory's time D/v is 5 ms or longer
        at the DOE's fastest 100 mm/s, and a 4 ms update resolves it; the law's numpy evaluation
        over 256 nodes is the loop's largest Python cost).
    wear_hz : float
        Wear integration, Hz. Default 50 Hz (assumed: wear changes over a run, not a step; 2 mm
        of sliding per update at 100 mm/s against a 2 m run).
    thermal_hz : float
        Flash and bulk temperature update, Hz. Default 100 Hz (assumed: thermal time constants of
        0.1 s and longer).
    pose_hz : float
        Logging of body poses, Hz. Default 100 Hz (assumed: smooth replay).
    patch_hz : float
        Logging of the contact patch fields, Hz. Default 10 Hz (assumed: 256 nodes x several fields
        per frame; 10 Hz shows their evolution over a 20 s run).
    """

    pneumatics_hz: float = 500.0
    friction_hz: float = 250.0
    wear_hz: float = 50.0
    thermal_hz: float = 100.0
    pose_hz: float = 100.0
    patch_hz: float = 10.0

    def __post_init__(self):
        _post_check(self, [f.name for f in dataclasses.fields(self)])

    def as_dict(self) -> dict[str, float]:
        """Component name (field without ``_hz``) -> rate, Hz."""
        return {f.name[:-3]: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class Scenario:
    """A fully resolved scenario (all numbers SI).

    Attributes
    ----------
    name : str
        Scenario name (default: the file stem).
    description : str
        Free text (default empty).
    seed : int
        Seed of the run's ``numpy.random.Generator``, ``>= 0`` (default 0).
    source : str
        Path of the file it was loaded from, ``"<dict>"`` if built from a dict.
    scene, sample, test, contact, controller, rates
        The resolved sections.
    pneumatics : PneumaticParams
        The pneumatic chain (regulator, tubing, cylinder, seal): the defaults of
        :mod:`lft_twin.plant.pneumatics` overridden by ``[pneumatics.regulator]`` and
        ``[pneumatics.cylinder]`` (for calibrated or perturbed plants).
    """

    name: str
    description: str
    seed: int
    source: str
    scene: SceneConfig
    sample: SampleConfig
    test: TestConfig
    contact: ContactConfig
    controller: ControllerConfig
    rates: RatesConfig
    pneumatics: PneumaticParams = field(default_factory=PneumaticParams)

    def to_dict(self) -> dict:
        """Fully resolved, JSON-serialisable dict (for ``summary.json``).

        Its layout mirrors the attributes: ``{"name", "description", "seed", "source", "scene":
        {"parts", "timestep_s", "part_params": {part: dataclasses.asdict(params)}}, "sample": {...},
        "test": {...}, "contact": {...}, "controller": {..., "load_steps": [[t_s, setpoint_n], ...]},
        "rates": {...}}``; tuples become lists.
        """
        def plain(x):
            if isinstance(x, Mapping):
                return {str(k): plain(v) for k, v in x.items()}
            if isinstance(x, (list, tuple)):
                return [plain(v) for v in x]
            if dataclasses.is_dataclass(x) and not isinstance(x, type):
                return plain(dataclasses.asdict(x))
            if isinstance(x, bool) or x is None or isinstance(x, (int, str)):
                return x
            if isinstance(x, float):
                return x
            if hasattr(x, "item"):  # numpy scalar
                return x.item()
            return str(x)

        out = {"name": self.name, "description": self.description, "seed": self.seed, "source": self.source}
        for sec in ("scene", "sample", "test", "contact", "controller", "rates", "pneumatics"):
            obj = getattr(self, sec)
            out[sec] = {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        return out


# --------------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------------

def _scenarios_dir():
    return files("lft_twin.scenarios")


#: Study files lie beside the run scenarios in ``scenarios/``; each opens with its own table and is
#: run by its own command (it names the run scenario it builds on).
STUDY_FILES = {"campaign": "lft-twin campaign", "tuning": "lft-twin tune", "study": "lft-twin pitch-study"}


def _study_kind(text: str) -> str | None:
    """The study table a TOML text opens with (a key of :data:`STUDY_FILES`), or None."""
    m = re.search(r"^\[([A-Za-z_]+)\]", text, re.M)
    return m.group(1) if m and m.group(1) in STUDY_FILES else None


def packaged_scenarios() -> list[str]:
    """Sorted names of the run scenarios shipped in ``scenarios/*.toml`` (the study files beside
    them, :data:`STUDY_FILES`, are not run scenarios)."""
    return sorted(p.name[:-5] for p in _scenarios_dir().iterdir() if p.name.endswith(".toml")
                  and _study_kind(p.read_text(encoding="utf-8")) is None)


def load_scenario(path_or_name) -> Scenario:
    """Read and resolve a scenario file.

    Parameters
    ----------
    path_or_name : str or os.PathLike
        Path of a ``.toml`` file, or the bare name of a packaged scenario (``"quickstart"``; see
        :func:`packaged_scenarios`).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Missing file, unknown packaged name (lists the names), TOML syntax error (file and line) or
        any error of :func:`scenario_from_dict`.
    """
    s = str(path_or_name)
    p = Path(s)
    if p.suffix == ".toml" or "/" in s or "\\" in s or p.exists():
        if not p.is_file():
            raise ScenarioError(f"{s}: scenario file not found; allowed an existing .toml file or a packaged "
                                f"scenario name: {', '.join(packaged_scenarios())}", source=s)
        text = p.read_text(encoding="utf-8")
        source = s
        base_dir = p.parent
    else:
        names = packaged_scenarios()
        study = _scenarios_dir() / f"{s}.toml"
        if s not in names and study.is_file():
            kind = _study_kind(study.read_text(encoding="utf-8"))
            raise ScenarioError(f"{s}: a [{kind}] study file, not a run scenario; allowed: run it with "
                                f"{STUDY_FILES[kind]} {s}, or run one of: {', '.join(names)}", source=s)
        if s not in names:
            raise ScenarioError(f"{s}: unknown scenario {s!r} (not a file, not a packaged scenario); allowed a "
                                f"path to a .toml file or one of: {', '.join(names)}", source=s)
        res = _scenarios_dir() / f"{s}.toml"
        text = res.read_text(encoding="utf-8")
        source = str(res)
        base_dir = Path(source).parent
    kind = _study_kind(text)
    if kind is not None:
        raise ScenarioError(f"{source}: a [{kind}] study file, not a run scenario; allowed: run it with "
                            f"{STUDY_FILES[kind]} {s}", source=source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        where = f"line {m.group(1)}, column {m.group(2)}" if m else "line ?"
        reason = re.sub(r"\s*\(at line \d+, column \d+\)", "", msg) if m else msg
        raise ScenarioError(f"{source}: {where}: TOML syntax error: {reason}; allowed TOML 1.0 syntax "
                            f"(key = value, [section] headers, quoted strings)", source=source) from exc
    return _resolve(data, source, base_dir, default_name=Path(source).stem)


def scenario_from_dict(d: Mapping, source: str = "<dict>") -> Scenario:
    """Resolve a scenario given as a dict of the TOML layout (same validation as a file).

    Parameters
    ----------
    d : mapping
        The parsed TOML document (``{"scene": {"parts": [...]}, "test": {...}, ...}``).
    source : str
        Name used in messages and stored in :attr:`Scenario.source`; a relative ``pid_file`` is
        resolved against its folder when it names a file, else against the working directory.

    Raises
    ------
    ScenarioError
    """
    if not isinstance(d, Mapping):
        raise ScenarioError(f"{source}: a scenario must be a mapping of sections, got {type(d).__name__}; "
                            f"allowed sections {', '.join(SECTIONS)}", source=source)
    p = Path(source)
    base_dir = p.parent if source != "<dict>" and p.is_file() else Path.cwd()
    return _resolve(d, source, base_dir, default_name=p.stem if source != "<dict>" else "unnamed")


def _resolve(d: Mapping, source: str, base_dir: Path, default_name: str) -> Scenario:
    r = _Reader(source)
    for key in d:
        if key not in SECTIONS:
            raise r.section_error(key, "unknown section", f"sections {', '.join(SECTIONS)}")
    # [scenario]
    meta = r.read(r.table(d, "scenario"), "scenario")
    name = r.string("scenario", "name", meta["name"].raw, "a string") if "name" in meta else default_name
    description = (r.string("scenario", "description", meta["description"].raw, "a string")
                   if "description" in meta else "")
    seed = r.integer("scenario", "seed", meta["seed"].raw, 0, 2**63 - 1) if "seed" in meta else 0

    scene = _resolve_scene_parts(r, d)
    sample, material = _resolve_sample(r, d)
    part_params = _resolve_part_params(r, d, scene, sample)
    scene_cfg = SceneConfig(parts=scene["parts"], timestep_s=scene["timestep_s"], part_params=part_params,
                            fidelity=scene["fidelity"], fast_forward=scene["fast_forward"], loop=scene["loop"])
    pneumatics = _resolve_pneumatics(r, d)
    test = _resolve_test(r, d, sample, pneumatics)
    contact = _resolve_contact(r, d, material, scene_cfg)
    controller = _resolve_controller(r, d, base_dir, scene_cfg, pneumatics)
    rates = _resolve_rates(r, d, scene_cfg.timestep_s, controller)
    if controller.program == "sequence":
        _check_sequence(r, d, test)
        _check_speed_above_regularisation(r, d, test, contact)
    return Scenario(name=name, description=description, seed=seed, source=source, scene=scene_cfg,
                    sample=sample, test=test, contact=contact, controller=controller, rates=rates,
                    pneumatics=pneumatics)


#: The slowest sliding speed accepted, as a multiple of the friction regularisation speed: below
#: about 10 v_reg the friction is visibly viscous (F = F_c v / v_reg) instead of the law's.
MIN_SPEED_OVER_V_REG = 10.0


def _check_speed_above_regularisation(r: _Reader, d: Mapping, test: TestConfig, contact: ContactConfig) -> None:
    """Refuse a sliding speed at which the friction regularisation, not the law, sets the friction."""
    v_min = MIN_SPEED_OVER_V_REG * contact.friction_v_reg_m_per_s
    if test.sliding_speed_m_per_s < v_min:
        t = d.get("test", {})
        key = next((k for k in t if k.startswith("sliding_speed")), "sliding_speed_m_per_s")
        raise r.error("test", key, t.get(key, test.sliding_speed_m_per_s),
                      f"sliding speed {_fmt(test.sliding_speed_m_per_s)} m/s is below {_fmt(MIN_SPEED_OVER_V_REG)} x "
                      f"the friction regularisation speed [contact] friction_v_reg = "
                      f"{_fmt(contact.friction_v_reg_m_per_s)} m/s, where friction turns viscous instead of "
                      f"following the law; lower friction_v_reg (and keep the timestep) to slide slower",
                      f"sliding speed >= {_fmt(v_min)} m/s")


def _resolve_scene_parts(r: _Reader, d: Mapping) -> dict:
    v = r.read(r.table(d, "scene"), "scene")
    allowed_parts = f"a list of part names from: {', '.join(PART_ORDER)}"
    if "parts" not in v:
        raise r.error("scene", "parts", _MISSING, "required: the scene's parts", allowed_parts)
    raw = v["parts"].raw
    if not isinstance(raw, (list, tuple)) or not all(isinstance(p, str) for p in raw):
        raise r.error("scene", "parts", raw, "not a list of part names", allowed_parts)
    try:
        parts = check_parts(raw, source=r.source)
    except SceneError as exc:
        msg = str(exc)
        prefix = f"{r.source}: "
        msg = msg[len(prefix):] if msg.startswith(prefix) else msg
        allowed = allowed_parts if "valid parts" not in msg else "each of the valid parts at most once"
        if "needs part" in msg or "choose one fixture" in msg:
            allowed = "each part once, one fixture, every part's required parts present (lft-twin parts)"
        raise r.error("scene", "parts", list(raw), msg, allowed) from exc
    timestep = _RANGES["timestep_s"]
    if "timestep_s" in v:
        ts = r.check("scene", v["timestep_s"], timestep[0], timestep[1], timestep[2])
    else:
        ts = 5e-4
    fidelity = "full"
    if "fidelity" in v:
        fidelity = r.string("scene", "fidelity", v["fidelity"].raw, " or ".join(map(repr, FIDELITIES)))
        if fidelity not in FIDELITIES:
            raise r.error("scene", "fidelity", fidelity, "unknown fidelity", " or ".join(map(repr, FIDELITIES)))
    loop = "compiled"
    if "loop" in v:
        loop = r.string("scene", "loop", v["loop"].raw, " or ".join(map(repr, LOOPS)))
        if loop not in LOOPS:
            raise r.error("scene", "loop", loop, "unknown loop", " or ".join(map(repr, LOOPS)))
    ff = {}
    for key, field_name in (("fast_forward_max_jump_s", "max_jump_s"), ("fast_forward_max_slide_m", "max_jump_m"),
                            ("fast_forward_burst_s", "burst_s"), ("fast_forward_settle_s", "settle_s"),
                            ("fast_forward_hold_jump_s", "hold_jump_s"), ("fast_forward_relax_s", "relax_s")):
        if key in v:
            ff[field_name] = v[key]
    if "fast_forward_rate_tolerance" in v:
        tol = v["fast_forward_rate_tolerance"]
        r.number("scene", tol.key, tol.raw, "a fraction in (0, 1]")
        ff["rate_tolerance"] = tol
    try:
        ff_params = FastForwardParams(**{f: val.si for f, val in ff.items()})
    except ParameterError as exc:
        name, allowed = _parse_param_error(exc)
        bad = ff.get(name)
        if bad is None:
            raise r.section_error("scene", str(exc), "see lft_twin.fast_forward.FastForwardParams") from exc
        raise r.error("scene", bad.key, bad.raw, "outside the allowed range (in SI)", allowed) from exc
    return {"parts": parts, "timestep_s": ts, "fidelity": fidelity, "fast_forward": ff_params, "loop": loop}


def _resolve_sample(r: _Reader, d: Mapping):
    v = r.read(r.table(d, "sample"), "sample")
    names = available_materials()
    compound = "compound_A"
    if "compound" in v:
        compound = r.string("sample", "compound", v["compound"].raw, f"one of {', '.join(names)}")
        if compound not in names:
            raise r.error("sample", "compound", compound, "unknown compound", f"one of {', '.join(names)}")
    kw = {}
    for f in ("length_m", "width_m", "thickness_m", "edge_radius_m"):
        if f in v:
            kw[f] = v[f].si
    try:
        cfg = SampleConfig(compound=compound, **kw)
    except ParameterError as exc:
        fname, allowed = _parse_param_error(exc)
        fname = fname.split(".")[-1] if fname else None
        val = v.get(fname) or (v[next(iter(kw))] if kw else None)
        key, raw = (val.key, val.raw) if val else ("(geometry)", None)
        raise r.error("sample", key, raw, f"refused by SampleParams ({exc})", allowed or "see SampleParams") \
            from exc
    try:
        material = load_material(compound)
    except ParameterError as exc:
        raise r.error("sample", "compound", compound, f"material file refused: {exc}", "a valid material file") \
            from exc
    return cfg, material


_RANGE_RE = re.compile(r"^(?P<name>\S+) = .* is outside the allowed range (?P<range>.*)$")


def _parse_param_error(exc: ParameterError) -> tuple[str | None, str | None]:
    """(field name, allowed range) from a :func:`check_range` message, or (None, None)."""
    m = _RANGE_RE.match(str(exc))
    if m:
        return m.group("name"), m.group("range")
    m = re.match(r"^(?P<name>\S+) = .* is not one of (?P<choices>.*)$", str(exc))
    if m:
        return m.group("name"), "one of " + m.group("choices")
    return None, None


def _is_size_or_mass(name: str) -> bool:
    """Whether a part field is a mass, inertia or size that must be positive (not a position)."""
    if name.endswith(("_kg", "_kg_m2")):
        return True
    if (name.endswith("_m") and "_per_" not in name and not re.search(r"_[xyz]_m$", name)
            and name != "edge_radius_m"):
        return True
    return False


def _field_overrides(r: _Reader, section: str, default, t: Mapping) -> dict:
    """The fields a table overrides in a parameter dataclass, each checked for its type."""
    flds = {f.name: f for f in dataclasses.fields(default)}
    valid = ", ".join(f for f in flds if not dataclasses.is_dataclass(getattr(default, f)))
    over = {}
    for key, raw in t.items():
        if key not in flds or dataclasses.is_dataclass(getattr(default, key)):
            raise r.error(section, key, raw, f"unknown field of {type(default).__name__}", f"fields {valid}")
        cur = getattr(default, key)
        if isinstance(cur, str):
            r.string(section, key, raw, f"a string (default {cur!r})")
            over[key] = raw
        elif isinstance(cur, bool):
            if not isinstance(raw, bool):
                raise r.error(section, key, raw, "not true/false", "true or false")
            over[key] = raw
        elif isinstance(cur, int):
            over[key] = r.integer(section, key, raw, 0, None)
        else:
            over[key] = r.number(section, key, raw, "a number")
    return over


def _replace_checked(r: _Reader, section: str, default, over: dict, t: Mapping, doc: str):
    """``dataclasses.replace(default, **over)``, its range errors turned into scenario errors."""
    try:
        return dataclasses.replace(default, **over)
    except ParameterError as exc:
        fname, allowed = _parse_param_error(exc)
        fname = fname.split(".")[-1] if fname else None
        key = fname if fname in over else next(iter(over))
        raise r.error(section, key, t[key], f"refused by {type(default).__name__} ({exc})", allowed or doc) from exc


def _resolve_pneumatics(r: _Reader, d: Mapping) -> PneumaticParams:
    """``[pneumatics.regulator]`` and ``[pneumatics.cylinder]``: overrides of the pneumatic chain's
    parameter dataclasses (field names as in :mod:`lft_twin.plant.pneumatics`, SI units in them)."""
    base = PneumaticParams()
    tables = r.table(d, "pneumatics")
    parts = {}
    for name, t in tables.items():
        section = f"pneumatics.{name}"
        if name not in ("regulator", "cylinder"):
            raise r.section_error(section, f"unknown table {name!r}", "[pneumatics.regulator], [pneumatics.cylinder]")
        if not isinstance(t, Mapping):
            raise r.error("pneumatics", name, t, f"[pneumatics.{name}] must be a table", "a table of fields")
        default = getattr(base, name)
        parts[name] = _replace_checked(r, section, default, _field_overrides(r, section, default, t), t,
                                       "see lft_twin.plant.pneumatics")
    return dataclasses.replace(base, **parts) if parts else base


def _resolve_part_params(r: _Reader, d: Mapping, scene: dict, sample: SampleConfig) -> dict:
    parts = scene["parts"]
    tables = r.table(d, "parts")
    params = {n: DEFAULT_PARAMS[n] for n in parts}
    for pname, t in tables.items():
        section = f"parts.{pname}"
        if pname not in PARTS:
            raise r.section_error(section, f"unknown part {pname!r}", f"parts {', '.join(PART_ORDER)}")
        if pname not in parts:
            raise r.section_error(section, f"part {pname!r} is not in the scene",
                          f"[parts.<name>] tables for the scene's parts: {', '.join(parts)} "
                          f"(or add {pname!r} to [scene] parts)")
        if pname == "sample":
            raise r.section_error(section, "the sample's geometry is set in [sample], not in [parts.sample]",
                          "[sample] length_*, width_*, thickness_*, edge_radius_*, compound")
        if not isinstance(t, Mapping):
            raise r.error("parts", pname, t, f"[parts.{pname}] must be a table", "a table of part fields")
        over = _field_overrides(r, section, DEFAULT_PARAMS[pname], t)
        params[pname] = _replace_checked(r, section, DEFAULT_PARAMS[pname], over, t,
                                         "see the part's parameter documentation")
        # Masses, inertias and sizes the part dataclass does not check itself must still be positive.
        for key, x in over.items():
            if _is_size_or_mass(key) and isinstance(x, float) and not x > 0.0:
                raise r.error(section, key, t[key], "a mass, inertia or size must be positive",
                              "(0, inf) " + ("kg" if key.endswith("_kg") else "kg m2" if key.endswith("_kg_m2")
                                             else "m"))
    if "sample" in params:
        params["sample"] = sample.params()
    fixture = next((p for p in parts if p in FIXTURES), None)
    if fixture is not None:
        tmax = params[fixture].max_sample_thickness_m
        if sample.thickness_m > tmax:
            sv = r.read(r.table(d, "sample"), "sample").get("thickness_m")
            key, raw = (sv.key, sv.raw) if sv else ("thickness_m", sample.thickness_m)
            v = sv or _Val(key, raw, sample.thickness_m)
            raise r.error("sample", key, raw,
                          f"sample thicker than {fixture!r} accepts (max_sample_thickness_m = "
                          f"{_fmt(tmax)} m)", _range_text(0.001, tmax, "m", v=v))
    return params


def _limits(pneumatics: PneumaticParams | None = None):
    """(cylinder max force N, normal cell capacity N, drive max speed m/s) from the plant models
    (the scenario's pneumatic parameters where given)."""
    from lft_twin.plant.sensors import NORMAL_CELL
    from lft_twin.plant.servo_drive import ServoParams
    cyl = (pneumatics or PneumaticParams()).cylinder
    return cyl.max_force_n, NORMAL_CELL.capacity_n, ServoParams().max_speed_m_per_s


def _load_limit_n(pneumatics: PneumaticParams | None = None) -> tuple[float, str]:
    cyl, cell, _ = _limits(pneumatics)
    return min(cyl, cell), ("the normal load cell capacity" if cell <= cyl else "the cylinder's maximum force")


def _resolve_test(r: _Reader, d: Mapping, sample: SampleConfig, pneumatics: PneumaticParams) -> TestConfig:
    v = r.read(r.table(d, "test"), "test")
    cyl, cell, vmax = _limits(pneumatics)
    limit = min(cyl, cell)
    area = sample.area_m2
    if "nominal_pressure_pa" in v and "normal_load_n" in v:
        p, f = v["nominal_pressure_pa"], v["normal_load_n"]
        raise r.error("test", f.key, f.raw, f"given together with {p.key} = {p.raw!r}",
                      "either nominal_pressure_pa|_kpa|_mpa or normal_load_n, not both")
    if "normal_load_n" in v:
        val = v["normal_load_n"]
        load = val.si
        how = f"normal load {_fmt(load)} N"
        allowed = f"(0, {_fmt(limit)}] N"
    else:
        val = v.get("nominal_pressure_pa") or _Val("nominal_pressure_pa", 2.0e5, 2.0e5)
        load = val.si * area
        how = (f"normal load {_fmt(val.si / 1e6)} MPa x {_fmt(area)} m2 (sample area) = {_fmt(load)} N")
        plim = limit / area
        allowed = f"(0, {_fmt(limit)}] N, i.e. nominal pressure (0, {_fmt(plim / 1e6)}] MPa on this sample"
    if not (math.isfinite(load) and load > 0.0):
        raise r.error("test", val.key, val.raw, f"{how}: the normal load must be positive", allowed)
    if load > cyl:
        also = f" and the normal load cell capacity {_fmt(cell)} N" if load > cell else ""
        raise r.error("test", val.key, val.raw,
                      f"{how} exceeds the normal-load cylinder's maximum force {_fmt(cyl)} N "
                      f"(CylinderParams.max_force_n){also}", allowed)
    if load > cell:
        raise r.error("test", val.key, val.raw,
                      f"{how} exceeds the normal load cell capacity {_fmt(cell)} N (NORMAL_CELL.capacity_n)",
                      allowed)
    speeds = {}
    for base, default in (("sliding_speed", 0.1), ("travel_speed", 0.5)):
        fname = base + "_m_per_s"
        if fname in v:
            sv = v[fname]
            if not sv.si > 0.0:
                raise r.error("test", sv.key, sv.raw, f"{base.replace('_', ' ')} must be positive",
                              _range_text(0.0, vmax, "m/s", True, False, sv))
            r.check("test", sv, 0.0, vmax, "m/s", lo_open=True,
                    reason=f"{base.replace('_', ' ')} above the servo drive's limit {_fmt(vmax)} m/s "
                           f"(ServoParams.max_speed_m_per_s: 5000 rpm x 25 mm lead)")
            speeds[fname] = sv.si
        else:
            speeds[fname] = default
    kw = {}
    if "n_runin_runs" in v:
        kw["n_runin_runs"] = r.integer("test", "n_runin_runs", v["n_runin_runs"].raw, 0, 1000)
    if "n_measured_runs" in v:
        kw["n_measured_runs"] = r.integer("test", "n_measured_runs", v["n_measured_runs"].raw, 1, 1000)
    if "steady_window_trim" in v:
        sv = v["steady_window_trim"]
        r.number("test", sv.key, sv.raw, "a fraction in [0, 0.45]")
        kw["steady_window_trim"] = r.check("test", _Val(sv.key, sv.raw, float(sv.raw)), 0.0, 0.45, "")
    if "ambient_temp_c" in v:
        lo, hi, unit, _, _ = _RANGES["ambient_temp_c"]
        kw["ambient_temp_c"] = r.check("test", v["ambient_temp_c"], lo, hi, unit)
    pressure = val.si if val.key.startswith("nominal_pressure") else load / area
    return TestConfig(normal_load_n=load, nominal_pressure_pa=pressure, **speeds, **kw)


def _check_sequence(r: _Reader, d: Mapping, test: TestConfig) -> None:
    """Refuse a test that the sequence's own parameters refuse.

    :class:`lft_twin.controllers.sequence.SequenceParams` limits the load setpoint to the rig's rated
    load range (0-489 N, Table 3-2), below the 500 N cell; the run would otherwise fail at build.
    """
    from lft_twin.controllers.sequence import SequenceParams

    try:
        dataclasses.replace(SequenceParams.load(), load_setpoint_n=test.normal_load_n,
                            n_runin_runs=test.n_runin_runs, n_measured_runs=test.n_measured_runs)
    except ParameterError as exc:
        v = r.read(r.table(d, "test"), "test")
        fname, allowed = _parse_param_error(exc)
        if fname == "load_setpoint_n" or fname is None:
            val = v.get("normal_load_n") or v.get("nominal_pressure_pa")
            key, raw = (val.key, val.raw) if val else ("nominal_pressure_pa", test.nominal_pressure_pa)
            reason = (f"normal load {_fmt(test.normal_load_n)} N refused by the test sequence ({exc}); "
                      f"its range is the rig's rated load range (Table 3-2: 0-110 lbf, 489 N)")
        else:
            val = v.get(fname)
            key, raw = (val.key, val.raw) if val else (fname, getattr(test, fname, None))
            reason = f"refused by the test sequence ({exc})"
        raise r.error("test", key, raw, reason, allowed or "see controllers/params/sequence.toml") from exc


def _law_error(r: _Reader, section: str, over: Mapping, exc: ParameterError, law: str, kind: str,
               valid: list[str]) -> ScenarioError:
    msg = str(exc)
    m = re.search(r"unknown parameter '([^']+)'", msg)
    if m and m.group(1) in over:
        k = m.group(1)
        return r.error(section, k, over[k], f"unknown parameter of {kind} {law!r}", f"parameters {', '.join(valid)}")
    fname, allowed = _parse_param_error(exc)
    if fname in over:
        return r.error(section, fname, over[fname], f"refused by {kind} {law!r} ({msg})", allowed or "see the law")
    key = next(iter(over), "(defaults)")
    return r.error(section, key, over.get(key), f"{kind} {law!r} refused its parameters ({msg})",
                   allowed or f"parameters {', '.join(valid)}")


def _sample_defaults(registry, law: str, material) -> dict:
    """``material`` (compound name) and ``density_kg_m3`` for a law whose constructor takes them."""
    try:
        params = inspect.signature(registry.get(law)).parameters
    except (ParameterError, TypeError, ValueError):
        return {}
    out = {}
    if "material" in params:
        out["material"] = material.name
    if "density_kg_m3" in params:
        out["density_kg_m3"] = material.density_kg_m3
    return out


def _resolve_law(r: _Reader, section: str, law: str, over: Mapping, base: dict, kind: str, make, registry):
    merged = {**base, **dict(over)}
    try:
        cls = registry.get(law)
        valid = list(inspect.signature(cls).parameters)
    except ParameterError:
        valid = []
    try:
        make(law, merged)
    except ParameterError as exc:
        raise _law_error(r, section, over, exc, law, kind, valid) from exc
    return merged


def _resolve_contact(r: _Reader, d: Mapping, material, scene: SceneConfig) -> ContactConfig:
    t = r.table(d, "contact")
    v = r.read(t, "contact")
    if "contact" in d and not scene.has("sample"):
        raise r.section_error("contact", "the contact patch needs part 'sample' (its bottom face is the patch)",
                      "[contact] only with 'sample' in [scene] parts")
    kw = {}
    if "nx" in v:
        kw["nx"] = r.integer("contact", "nx", v["nx"].raw, 2, 200)
    if "ny" in v:
        kw["ny"] = r.integer("contact", "ny", v["ny"].raw, 1, 200)
    if "friction_v_reg_m_per_s" in v:
        lo, hi, unit, lo_open, hi_open = _RANGES["friction_v_reg_m_per_s"]
        kw["friction_v_reg_m_per_s"] = r.check("contact", v["friction_v_reg_m_per_s"], lo, hi, unit,
                                               lo_open=lo_open)
    flaw = "savkoor"
    if "friction_law" in v:
        flaw = r.string("contact", "friction_law", v["friction_law"].raw, f"one of {', '.join(FRICTION_LAWS.names())}")
        if flaw not in FRICTION_LAWS:
            raise r.error("contact", "friction_law", flaw, "unknown friction law",
                          f"one of {', '.join(FRICTION_LAWS.names())}")
        flaw = flaw.strip().lower()
    wlaw = "semi_empirical"
    if "wear_law" in v:
        wlaw = r.string("contact", "wear_law", v["wear_law"].raw, f"one of {', '.join(WEAR_LAWS.names())}")
        if wlaw not in WEAR_LAWS:
            raise r.error("contact", "wear_law", wlaw, "unknown wear law", f"one of {', '.join(WEAR_LAWS.names())}")
        wlaw = wlaw.strip().lower()
    fover = r.table(t, "contact.friction_params")
    wover = r.table(t, "contact.wear_params")
    fbase = {"savkoor": dict(material.savkoor), "coulomb": {"mu": 1.0}}.get(flaw, {})
    wbase = {"semi_empirical": dict(material.wear_semi_empirical)}.get(wlaw, {})
    # laws that take the sample's compound or its density get them from [sample] by default
    fbase.update(_sample_defaults(FRICTION_LAWS, flaw, material))
    wbase.update(_sample_defaults(WEAR_LAWS, wlaw, material))
    fparams = _resolve_law(r, "contact.friction_params", flaw, fover, fbase, "friction law", make_friction_law,
                           FRICTION_LAWS)
    wparams = _resolve_law(r, "contact.wear_params", wlaw, wover, wbase, "wear law", make_wear_law, WEAR_LAWS)
    return ContactConfig(friction_law=flaw, friction_params=fparams, wear_law=wlaw, wear_params=wparams, **kw)


#: Parts each program needs, with why (a fixture is either design).
_PROGRAM_NEEDS = {
    "sequence": (("drive", "moves the carriage (steps 2, 4, 6, 8)"),
                 ("track_lift", "lowers and raises the guides (steps 3, 5, 7, 8)"),
                 ("cylinder", "applies the normal load (step 3)"),
                 ("fixture", "holds the sample"),
                 ("sample", "is the specimen"),
                 ("scale", "step 7 weighs the sample")),
    "load_steps": (("cylinder", "applies the scheduled load"),
                   ("fixture", "holds the sample and carries the normal load cell"),
                   ("sample", "is pressed on the surface")),
}


def _resolve_controller(r: _Reader, d: Mapping, base_dir: Path, scene: SceneConfig,
                        pneumatics: PneumaticParams) -> ControllerConfig:
    t = r.table(d, "controller")
    v = r.read(t, "controller")
    program = "sequence"
    if "program" in v:
        program = r.string("controller", "program", v["program"].raw, f"one of {', '.join(map(repr, PROGRAMS))}")
        if program not in PROGRAMS:
            raise r.error("controller", "program", program, "unknown program", f"one of {', '.join(map(repr, PROGRAMS))}")
    for part, why in _PROGRAM_NEEDS[program]:
        present = scene.fixture is not None if part == "fixture" else scene.has(part)
        if not present:
            shown = "fixture_original' or 'fixture_four_bearing" if part == "fixture" else part
            other = "load_steps" if program == "sequence" else "sequence"
            raise r.error("controller", "program", program,
                          f"controller.program = {program!r} needs part '{shown}' ({why}); add it to [scene] "
                          f"parts or use program = {other!r}",
                          f"program {program!r} with parts "
                          + ", ".join(p if p != "fixture" else "a fixture" for p, _ in _PROGRAM_NEEDS[program]))
    kw: dict[str, Any] = {"program": program}
    daq = ControllerConfig.daq_rate_hz
    if "daq_rate_hz" in v:
        lo, hi, unit, _, _ = _RANGES["daq_rate_hz"]
        daq = r.check("controller", v["daq_rate_hz"], lo, hi, unit)
    kw["daq_rate_hz"] = daq
    if "jitter_s" in v:
        kw["jitter_s"] = r.check("controller", v["jitter_s"], 0.0, 0.5 / daq, "s",
                                 reason=f"outside [0, half the loop period of {_fmt(daq)} Hz]")
    if "pid_file" in v:
        raw = r.string("controller", "pid_file", v["pid_file"].raw, "a path to a PID TOML file")
        path = Path(raw).expanduser()
        if not path.is_absolute():
            path = base_dir / path
        if not path.is_file():
            raise r.error("controller", "pid_file", raw, f"file not found ({path})",
                          "a path to a PID TOML file with a [pid] table, relative to the scenario file")
        from lft_twin.controllers.labview_pid import PidParams
        try:
            PidParams.load(path)
        except (ParameterError, tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as exc:
            raise r.error("controller", "pid_file", raw, f"PID file refused: {exc}",
                          "a [pid] table with every key of controllers/params/normal_load_pid.toml") from exc
        kw["pid_file"] = str(path)
    limit, limit_name = _load_limit_n(pneumatics)
    steps_raw = t.get("load_step", [])
    if not isinstance(steps_raw, list) or not all(isinstance(s, Mapping) for s in steps_raw):
        raise r.error("controller", "load_step", steps_raw, "not an array of tables",
                      "[[controller.load_step]] tables with t_s|t_ms and setpoint_n")
    dur = None
    if "duration_s" in v:
        dur = r.check("controller", v["duration_s"], 0.0, _RANGES["duration_s"][1], "s", lo_open=True)
    if program == "sequence":
        if steps_raw:
            raise r.error("controller", "load_step", f"{len(steps_raw)} table(s)",
                          "load steps are only used by program = 'load_steps'",
                          "no [[controller.load_step]] with program = 'sequence'")
        if dur is not None:
            raise r.error("controller", v["duration_s"].key, v["duration_s"].raw,
                          "duration is only used by program = 'load_steps' (a sequence ends when its runs are done)",
                          "no duration_* with program = 'sequence'")
        return ControllerConfig(**kw)
    if not steps_raw:
        raise r.error("controller", "load_step", [], "program = 'load_steps' needs at least one load step",
                      "one or more [[controller.load_step]] tables with t_s|t_ms and setpoint_n")
    if dur is None:
        raise r.error("controller", "duration_s", _MISSING, "program = 'load_steps' needs its run time",
                      "duration_s|duration_ms > 0")
    steps = []
    for i, st in enumerate(steps_raw):
        sec = f"controller.load_step[{i}]"
        sv = r.read(st, sec, "controller.load_step")
        for need in ("t_s", "setpoint_n"):
            if need not in sv:
                shown = "t_s|t_ms" if need == "t_s" else need
                raise r.error(sec, shown, _MISSING, "required in every load step", "keys t_s|t_ms, setpoint_n")
        tv, fv = sv["t_s"], sv["setpoint_n"]
        t_prev = steps[-1][0] if steps else None
        if t_prev is None:
            ts = r.check(sec, tv, 0.0, dur, "s", hi_open=True, reason="outside [0, duration)")
        else:
            ts = r.check(sec, tv, t_prev, dur, "s", lo_open=True, hi_open=True,
                         reason="times must increase strictly and stay below duration")
        f = r.check(sec, fv, 0.0, limit, "N", reason=f"setpoint outside [0, {limit_name} {_fmt(limit)} N]")
        steps.append((ts, f))
    kw["load_steps"] = tuple(steps)
    kw["duration_s"] = dur
    return ControllerConfig(**kw)


def _resolve_rates(r: _Reader, d: Mapping, timestep_s: float, controller: ControllerConfig) -> RatesConfig:
    v = r.read(r.table(d, "rates"), "rates")
    defaults = RatesConfig()
    kw = {}
    cv = r.read(r.table(d, "controller"), "controller")
    daq = controller.daq_rate_hz
    checks = [("controller", cv.get("daq_rate_hz") or _Val("daq_rate_hz", daq, daq), "daq_rate_hz" in cv)]
    for f in dataclasses.fields(RatesConfig):
        if f.name in v:
            val = v[f.name]
            r.check("rates", val, 0.0, None, "Hz", lo_open=True)
            kw[f.name] = val.si
        else:
            val = _Val(f.name, getattr(defaults, f.name), getattr(defaults, f.name))
        checks.append(("rates", val, f.name in v))
    for section, val, was_given in checks:
        rate = val.si
        n = 1.0 / (rate * timestep_s)
        if abs(n - round(n)) > 1e-9 or round(n) < 1:
            lo_n = max(1, math.floor(n))
            cands = sorted({1.0 / (k * timestep_s) for k in (lo_n, max(1, math.ceil(n)))}, reverse=True)
            near = " or ".join(f"{_fmt(c)} Hz" for c in cands)
            given = "" if was_given else " (the default rate)"
            raise r.error(section, val.key, val.raw,
                          f"period 1/{_fmt(rate)} Hz = {_fmt(1e3 / rate)} ms is {n:.6g} timesteps of "
                          f"{_fmt(timestep_s * 1e3)} ms{given}, not a whole number (a component's period must be "
                          f"a whole multiple of the physics timestep, as dm_control's composer requires)",
                          f"rates 1 / (k x {_fmt(timestep_s)} s) for whole k >= 1, nearest {near}")
    return RatesConfig(**kw)
