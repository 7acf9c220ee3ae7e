"""Write a run series to one Rerun ``.rrd`` file, and read it back.

The writer uses a dedicated :class:`rerun.RecordingStream` (never the global recording, so it
works inside worker processes) that streams into a file, and logs every time-varying quantity
as columns with ``send_columns``; only static things (box geometry, series names, node
positions, the blueprint) use single ``log`` calls.

Entity layout (all temporal data on the duration timeline ``"sim_time"``, from the simulated
seconds of the records; ``runs/*`` also on the sequence timeline ``"run"``, the run index):

==========================================  =====================================================
``signals/normal_load``                     Scalars, 2 series: normal force, setpoint (N)
``signals/pneumatics/regulator_cmd``        Scalars: regulator command (V)
``signals/pneumatics/chamber_pressure``     Scalars: chamber gauge pressure (Pa)
``signals/friction``                        Scalars: friction force (N)
``signals/cof``                             Scalars: friction coefficient (1)
``signals/carriage``                        Scalars, 2 series: position (m), velocity (m/s)
``signals/servo_torque``                    Scalars: servo torque (N m)
``signals/fixture_pitch``                   Scalars: inner fixture pitch (rad)
``signals/sample_temp``                     Scalars: contact-layer temperature (degC)
``signals/sequence_state``                  Scalars: state code (+ static AnyValues code/name table)
``signals/run_index``                       Scalars: run number
``signals/extra/<name>``                    Scalars: any signal not in :data:`~lft_twin.records.SIGNALS`
``runs/scale_mass_g``                       Scalars: scale reading after each run (g), if any
``runs/mass_loss_mg``                       Scalars: mass lost in the run (mg)
``runs/mean_cof``                           Scalars: mean friction coefficient of the run (1)
``runs/normal_rms_error_n``                 Scalars: RMS normal-load error (N)
``runs/run_in``                             Scalars: 1 for run-in runs, 0 otherwise
``rig/<body>``                              static Boxes3D (body frame) + Transform3D columns
``patch/pressure``                          static Points3D positions (x, y, 0) of the nodes +
                                            Points3D colors columns (pressure colormap)
``patch/peak_pressure``                     Scalars: highest node pressure per snapshot (Pa)
``patch/wear_profile``                      Points3D (x, y, -depth * wear_z_scale) after each run
``patch/wear_profile/mid_row``              LineStrips3D: the same along x for the middle y row
``patch/wear_max_um``                       Scalars: deepest node wear after each run (um)
==========================================  =====================================================

Signals that a :class:`~lft_twin.records.SeriesLog` lacks are skipped (a group with one of two
members present holds only that member). Every ``signals/*`` and ``runs/*`` entity carries a static
``SeriesLines:names`` with the series labels (unit included).

Times are converted to integer nanoseconds with rounding (``round(t_s * 1e9)``); rerun's own
float-seconds conversion truncates (0.3 s would become 299 999 999 ns).
"""
from __future__ import annotations

import contextlib
import os
import pathlib
import uuid
from collections.abc import Sequence
from typing import Any

import numpy as np

from lft_twin.errors import LftTwinError
from lft_twin.records import SIGNALS, PatchLog, PoseLog, RunSummary, SeriesLog

__all__ = [
    "PRESSURE_RANGE_PA",
    "RecordingError",
    "SIGNAL_GROUPS",
    "TIMELINE",
    "RUN_TIMELINE",
    "WEAR_Z_SCALE",
    "pack_rgba",
    "pressure_colormap",
    "read_recording",
    "write_recording",
]

#: Name of the duration timeline holding simulated time.
TIMELINE = "sim_time"
#: Name of the sequence timeline holding the run index (``runs/*`` only).
RUN_TIMELINE = "run"

#: Entity (under ``signals/``) -> list of (signal name, series label), in series order.
SIGNAL_GROUPS: dict[str, list[tuple[str, str]]] = {
    "normal_load": [("normal_force_n", "normal force [N]"), ("normal_setpoint_n", "setpoint [N]")],
    # The two pneumatic signals differ by five decades (V vs Pa): one plot each.
    "pneumatics/regulator_cmd": [("regulator_cmd_v", "regulator command [V]")],
    "pneumatics/chamber_pressure": [("chamber_pressure_pa", "chamber pressure [Pa]")],
    "friction": [("friction_force_n", "friction force [N]")],
    "cof": [("cof", "COF [1]")],
    "carriage": [("carriage_pos_m", "position [m]"), ("carriage_vel_m_per_s", "velocity [m/s]")],
    "servo_torque": [("servo_torque_nm", "servo torque [N m]")],
    "fixture_pitch": [("fixture_pitch_rad", "fixture pitch [rad]")],
    "sample_temp": [("sample_temp_c", "sample temperature [degC]")],
    "sequence_state": [("sequence_state", "sequence state [1]")],
    "run_index": [("run_index", "run index [1]")],
}
_STEP_ENTITIES = {"sequence_state", "run_index"}

#: Default colormap range of the contact pressure, Pa: 0 maps to the low end, 2 MPa (about four
#: times the mean pressure of a 400 N load on a 25 mm x 25 mm sample) to the high end; values
#: outside are clipped. Nodes with pressure <= 0 (out of contact) are drawn grey.
PRESSURE_RANGE_PA: tuple[float, float] = (0.0, 2.0e6)
#: Default vertical exaggeration of the wear profile, 1 (100: 10 um of wear is drawn as 1 mm).
WEAR_Z_SCALE: float = 100.0

# Viridis approximated by linear interpolation between 5 anchors (matplotlib's viridis at
# 0, 0.25, 0.5, 0.75, 1), RGB 0-255.
_CMAP_POS = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
_CMAP_RGB = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]],
                     dtype=float)
_NO_CONTACT_RGBA = np.array([128, 128, 128, 255], dtype=np.uint8)


class RecordingError(LftTwinError, ValueError):
    """The records handed to :func:`write_recording` are inconsistent (shapes, lengths)."""


# --------------------------------------------------------------------------------------------
# Colours
# --------------------------------------------------------------------------------------------
def pressure_colormap(pressure_pa: np.ndarray,
                      pressure_range_pa: tuple[float, float] = PRESSURE_RANGE_PA) -> np.ndarray:
    """Map contact pressures to RGBA colours.

    Parameters
    ----------
    pressure_pa : ndarray, any shape
        Contact pressure, Pa.
    pressure_range_pa : (float, float)
        Pressures mapped to the low and high end of the colormap, Pa (clipped outside).

    Returns
    -------
    ndarray of uint8, shape ``pressure_pa.shape + (4,)``
        Viridis-like colour (5-anchor piecewise-linear approximation), opaque; grey
        (128, 128, 128) where ``pressure_pa <= 0`` (no contact).
    """
    lo, hi = float(pressure_range_pa[0]), float(pressure_range_pa[1])
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise RecordingError(f"pressure_range_pa = {pressure_range_pa!r} must be finite with hi > lo")
    p = np.asarray(pressure_pa, dtype=float)
    u = np.clip((np.nan_to_num(p, nan=lo) - lo) / (hi - lo), 0.0, 1.0)
    rgba = np.empty(p.shape + (4,), dtype=np.uint8)
    for c in range(3):
        rgba[..., c] = np.rint(np.interp(u, _CMAP_POS, _CMAP_RGB[:, c])).astype(np.uint8)
    rgba[..., 3] = 255
    rgba[~(p > 0)] = _NO_CONTACT_RGBA
    return rgba


def pack_rgba(rgba: np.ndarray) -> np.ndarray:
    """Pack uint8 RGBA, shape (..., 4), into rerun's uint32 ``0xRRGGBBAA`` form, shape (...)."""
    c = np.asarray(rgba, dtype=np.uint32)
    return (c[..., 0] << 24) | (c[..., 1] << 16) | (c[..., 2] << 8) | c[..., 3]


def _rgba_u8(rgba: np.ndarray) -> np.ndarray:
    """Colour(s) as uint8 RGBA: floats are read as 0-1, integers as 0-255."""
    a = np.asarray(rgba)
    if a.shape[-1] == 3:
        alpha = np.ones(a.shape[:-1] + (1,), dtype=a.dtype) * (1.0 if a.dtype.kind == "f" else 255)
        a = np.concatenate([a, alpha], axis=-1)
    if a.dtype.kind == "f":
        return np.rint(np.clip(a, 0.0, 1.0) * 255.0).astype(np.uint8)
    return np.clip(a, 0, 255).astype(np.uint8)


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------
def _time_ns(t_s: np.ndarray, what: str) -> np.ndarray:
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1:
        raise RecordingError(f"{what} must be 1-D, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise RecordingError(f"{what} contains non-finite times")
    return np.rint(t * 1e9).astype(np.int64)


def _time_col(rr: Any, t_ns: np.ndarray, timeline: str = TIMELINE) -> Any:
    return rr.TimeColumn(timeline, duration=t_ns.astype("timedelta64[ns]"))


def _send_scalars(rec: Any, rr: Any, entity: str, indexes: list, values: np.ndarray,
                  names: Sequence[str], *, step: bool = False) -> None:
    """Send an (n,) or (n, m) float64 array as a Scalars column and log series names statically."""
    rec.send_columns(entity, indexes=indexes,
                     columns=rr.Scalars.columns(scalars=np.ascontiguousarray(values, dtype=np.float64)),
                     strict=True)
    kwargs: dict[str, Any] = {"names": list(names)}
    if step:
        kwargs["interpolation_mode"] = "StepAfter"
    rec.log(entity, rr.SeriesLines(**kwargs), static=True, strict=True)


def _log_signals(rec: Any, rr: Any, series: SeriesLog) -> list[str]:
    t_ns = _time_ns(series.t_s, "SeriesLog.t_s")
    n = t_ns.size
    for name, col in series.signals.items():
        if np.shape(col) != (n,):
            raise RecordingError(
                f"SeriesLog.signals[{name!r}] has shape {np.shape(col)}, expected ({n},) like t_s")
    tcol = [_time_col(rr, t_ns)]
    logged = []
    for group, members in SIGNAL_GROUPS.items():
        present = [(s, label) for s, label in members if s in series.signals]
        if not present:
            continue
        entity = f"signals/{group}"
        if len(present) == 1:
            values = np.asarray(series.signals[present[0][0]], dtype=np.float64)
        else:
            values = np.column_stack([np.asarray(series.signals[s], dtype=np.float64) for s, _ in present])
        _send_scalars(rec, rr, entity, tcol, values, [label for _, label in present],
                      step=group in _STEP_ENTITIES)
        logged.append(entity)
    for name in series.signals:
        if name not in SIGNALS:
            entity = f"signals/extra/{rr.escape_entity_path_part(name)}"
            _send_scalars(rec, rr, entity, tcol, np.asarray(series.signals[name], dtype=np.float64), [name])
            logged.append(entity)
    if series.state_names and "sequence_state" in series.signals:
        codes = sorted(series.state_names)
        rec.log("signals/sequence_state",
                rr.AnyValues(state_code=np.array(codes, dtype=np.int64),
                             state_name=[str(series.state_names[c]) for c in codes]),
                static=True, strict=True)
    return logged


def _run_end_times(runs: Sequence[RunSummary], series: SeriesLog, patch: PatchLog | None) -> np.ndarray:
    """End time of each run, s.

    Taken, in this order, from the runs' own ``end_t_s`` (when every run has one), from the
    last sample of that run in ``series.signals["run_index"]``, from ``patch.run_end_t_s`` (row i
    for ``runs[i]``, when the lengths agree), or from the cumulative sum of ``sim_time_s``.
    """
    ends = np.array([r.end_t_s for r in runs], dtype=float)
    if ends.size and np.all(np.isfinite(ends)):
        return ends
    t = np.asarray(series.t_s, dtype=float)
    if "run_index" in series.signals and t.size:
        ri = np.asarray(series.signals["run_index"])
        ends = []
        for r in runs:
            idx = np.flatnonzero(ri == r.run_index)
            if idx.size == 0:
                break
            ends.append(t[idx[-1]])
        else:
            return np.array(ends, dtype=float)
    if patch is not None and np.size(patch.run_end_t_s) == len(runs):
        return np.asarray(patch.run_end_t_s, dtype=float)
    return np.cumsum([r.sim_time_s for r in runs], dtype=float)


def _log_runs(rec: Any, rr: Any, runs: Sequence[RunSummary], series: SeriesLog,
              patch: PatchLog | None) -> list[str]:
    if not runs:
        return []
    t_ns = _time_ns(_run_end_times(runs, series, patch), "run end times")
    idx = [_time_col(rr, t_ns), rr.TimeColumn(RUN_TIMELINE, sequence=[int(r.run_index) for r in runs])]
    figures = {
        "scale_mass_g": ("sample mass (scale) [g]", [r.scale_mass_g for r in runs]),
        "mass_loss_mg": ("mass loss [mg]", [r.mass_loss_mg for r in runs]),
        "mean_cof": ("mean COF [1]", [r.mean_cof for r in runs]),
        "normal_rms_error_n": ("normal load RMS error [N]", [r.normal_rms_error_n for r in runs]),
        "run_in": ("run-in run [1]", [1.0 if r.run_in else 0.0 for r in runs]),
    }
    logged = []
    for key, (label, vals) in figures.items():
        v = np.asarray(vals, dtype=np.float64)
        if key == "scale_mass_g" and np.all(np.isnan(v)):
            continue  # no scale in the scene
        _send_scalars(rec, rr, f"runs/{key}", idx, v, [label])
        logged.append(f"runs/{key}")
    return logged


def _log_poses(rec: Any, rr: Any, poses: PoseLog) -> list[str]:
    t_ns = _time_ns(poses.t_s, "PoseLog.t_s")
    tcol = [_time_col(rr, t_ns)]
    logged = []
    for body in sorted(set(poses.boxes) | set(poses.bodies)):
        entity = f"rig/{rr.escape_entity_path_part(body)}"
        boxes = poses.boxes.get(body, [])
        if boxes:
            half = np.array([np.asarray(b[0], dtype=float).reshape(3) for b in boxes])
            off = np.array([np.asarray(b[1], dtype=float).reshape(3) for b in boxes])
            col = np.array([_rgba_u8(np.asarray(b[2]).reshape(-1)) for b in boxes])
            rec.log(entity, rr.Boxes3D(half_sizes=half, centers=off, colors=col), static=True, strict=True)
        if body in poses.bodies:
            pq = np.asarray(poses.bodies[body], dtype=float)
            if pq.shape != (t_ns.size, 7):
                raise RecordingError(
                    f"PoseLog.bodies[{body!r}] has shape {pq.shape}, expected ({t_ns.size}, 7)")
            xyzw = pq[:, [4, 5, 6, 3]]  # records use (w, x, y, z), rerun (x, y, z, w)
            rec.send_columns(entity, indexes=tcol,
                             columns=rr.Transform3D.columns(translation=pq[:, :3], quaternion=xyzw),
                             strict=True)
        logged.append(entity)
    return logged


def _log_patch(rec: Any, rr: Any, patch: PatchLog, pressure_range_pa: tuple[float, float],
               wear_z_scale: float) -> list[str]:
    xy = np.asarray(patch.node_xy_m, dtype=float)
    nx, ny = (int(v) for v in patch.grid_shape)
    n_nodes = xy.shape[0]
    if xy.ndim != 2 or xy.shape[1] != 2 or nx * ny != n_nodes:
        raise RecordingError(f"PatchLog.node_xy_m has shape {xy.shape}, grid_shape {patch.grid_shape}")
    logged = []
    t_ns = _time_ns(patch.t_s, "PatchLog.t_s")
    p = np.asarray(patch.pressure_pa, dtype=float)
    if p.shape != (t_ns.size, n_nodes):
        raise RecordingError(f"PatchLog.pressure_pa has shape {p.shape}, expected ({t_ns.size}, {n_nodes})")
    pos0 = np.column_stack([xy, np.zeros(n_nodes)])
    if t_ns.size:
        # Node positions do not change: static; only the colours are temporal.
        rec.log("patch/pressure", rr.Points3D(positions=pos0), static=True, strict=True)
        colors = pack_rgba(pressure_colormap(p, pressure_range_pa)).reshape(-1)
        rec.send_columns("patch/pressure", indexes=[_time_col(rr, t_ns)],
                         columns=rr.Points3D.columns(colors=colors).partition(np.full(t_ns.size, n_nodes)),
                         strict=True)
        _send_scalars(rec, rr, "patch/peak_pressure", [_time_col(rr, t_ns)], p.max(axis=1),
                      ["peak contact pressure [Pa]"])
        logged += ["patch/pressure", "patch/peak_pressure"]
    r_ns = _time_ns(patch.run_end_t_s, "PatchLog.run_end_t_s")
    w = np.asarray(patch.wear_depth_m, dtype=float)
    if w.shape != (r_ns.size, n_nodes):
        raise RecordingError(f"PatchLog.wear_depth_m has shape {w.shape}, expected ({r_ns.size}, {n_nodes})")
    if r_ns.size:
        tcol = [_time_col(rr, r_ns)]
        r = r_ns.size
        pos = np.empty((r, n_nodes, 3))
        pos[:, :, :2] = xy
        pos[:, :, 2] = -w * wear_z_scale
        rec.send_columns("patch/wear_profile", indexes=tcol,
                         columns=rr.Points3D.columns(positions=pos.reshape(-1, 3))
                         .partition(np.full(r, n_nodes)), strict=True)
        mid = pos.reshape(r, nx, ny, 3)[:, :, ny // 2, :]  # x-major node order: i * ny + j
        rec.send_columns("patch/wear_profile/mid_row", indexes=tcol,
                         columns=rr.LineStrips3D.columns(strips=list(mid)), strict=True)
        _send_scalars(rec, rr, "patch/wear_max_um", tcol, w.max(axis=1) * 1e6, ["max wear depth [um]"])
        logged += ["patch/wear_profile", "patch/wear_profile/mid_row", "patch/wear_max_um"]
    return logged


def _blueprint(rrb: Any, logged: set[str]) -> Any:
    def ts(entity: str, name: str) -> Any:
        return rrb.TimeSeriesView(origin=f"/{entity}", name=name)

    def present(pairs: list[tuple[str, str]]) -> list[Any]:
        return [ts(e, n) for e, n in pairs if e in logged]

    spatial = [rrb.Spatial3DView(origin="/rig", name="Rig")]
    if "patch/pressure" in logged:
        spatial.append(rrb.Spatial3DView(origin="/patch/pressure", name="Contact pressure"))
    if "patch/wear_profile" in logged:
        spatial.append(rrb.Spatial3DView(origin="/patch/wear_profile", name="Wear profile"))
    control = present([
        ("signals/normal_load", "Normal load vs setpoint"), ("signals/friction", "Friction force"),
        ("signals/cof", "COF"), ("signals/carriage", "Carriage"),
        ("signals/pneumatics/regulator_cmd", "Regulator command"),
        ("signals/pneumatics/chamber_pressure", "Chamber pressure"),
        ("signals/fixture_pitch", "Fixture pitch"),
    ])
    runs = present([
        ("runs/scale_mass_g", "Sample mass (scale)"), ("runs/mass_loss_mg", "Mass loss per run"),
        ("runs/mean_cof", "Mean COF per run"), ("runs/normal_rms_error_n", "Normal load RMS error"),
        ("patch/wear_max_um", "Max wear depth"),
    ])
    other = present([
        ("signals/servo_torque", "Servo torque"), ("signals/sample_temp", "Sample temperature"),
        ("signals/sequence_state", "Sequence state"), ("signals/run_index", "Run index"),
        ("patch/peak_pressure", "Peak contact pressure"),
    ]) + [ts(e, e.split("/")[-1]) for e in sorted(logged) if e.startswith("signals/extra/")]
    tabs = [rrb.Vertical(*views, name=name) for name, views in
            (("Control", control), ("Runs", runs), ("Other", other)) if views]
    right = rrb.Tabs(*tabs) if tabs else rrb.TimeSeriesView(origin="/signals", name="Signals")
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Tabs(*spatial), right, column_shares=[1, 1]),
        rrb.TimePanel(timeline=TIMELINE),
    )


def write_recording(path: str | os.PathLike, *, series: SeriesLog, poses: PoseLog | None = None,
                    patch: PatchLog | None = None, runs: Sequence[RunSummary] = (),
                    recording_name: str = "lft_twin", application_id: str = "lft_twin",
                    pressure_range_pa: tuple[float, float] = PRESSURE_RANGE_PA,
                    wear_z_scale: float = WEAR_Z_SCALE) -> pathlib.Path:
    """Write one run series to a Rerun ``.rrd`` file (no viewer), with a default blueprint.

    The file is written under a temporary name next to ``path`` and renamed when complete, so
    a reader never sees a half-written file. See the module docstring for the entity layout.

    Parameters
    ----------
    path : path-like
        Output file (``.rrd``); its folder must exist. Overwritten if present.
    series : SeriesLog
        Time series; signals it lacks are skipped.
    poses : PoseLog, optional
        Body poses and box geometry for the 3D view.
    patch : PatchLog, optional
        Contact-pressure snapshots and wear profiles.
    runs : sequence of RunSummary
        Per-run figures, logged at each run's end time (see :func:`_run_end_times`).
    recording_name : str
        Name of the recording shown in the viewer.
    application_id : str
        Rerun application id (the viewer keys blueprints by it).
    pressure_range_pa : (float, float)
        Colormap range of the contact pressure, Pa (default :data:`PRESSURE_RANGE_PA`).
    wear_z_scale : float
        Vertical exaggeration of the drawn wear profile, 1 (default :data:`WEAR_Z_SCALE`).

    Returns
    -------
    pathlib.Path
        The written file.

    Raises
    ------
    RecordingError
        If array shapes or lengths are inconsistent.
    """
    writer = RecordingWriter(path, recording_name=recording_name, application_id=application_id,
                             pressure_range_pa=pressure_range_pa, wear_z_scale=wear_z_scale)
    try:
        writer.append(series, poses, patch, runs)
    except BaseException:
        writer.abort()
        raise
    return writer.close()


@contextlib.contextmanager
def atomic_recording(path: str | os.PathLike, *, application_id: str, recording_name: str | None = None,
                     default_blueprint: Any = None):
    """A Rerun recording stream saving to ``path`` atomically: written under a temporary name next
    to it and renamed when the ``with`` block ends without error, removed if it raises.

    >>> with atomic_recording("out.rrd", application_id="lft_twin") as rec:   # doctest: +SKIP
    ...     rec.log("x", rr.Scalars(1.0))

    Parameters
    ----------
    path : path-like
        Output ``.rrd``; its folder must exist.
    application_id : str
        Rerun application id (the viewer keys blueprints by it).
    recording_name : str, optional
        Name shown in the viewer.
    default_blueprint : rerun blueprint, optional
        Layout saved with the recording.
    """
    import rerun as rr

    path = pathlib.Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.part")
    rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4(), make_default=False,
                             make_thread_default=False, send_properties=True)
    try:
        rec.save(tmp, default_blueprint=default_blueprint)
        if recording_name is not None:
            rec.send_recording_name(recording_name)
        yield rec
        rec.flush()
        rec.disconnect()
        os.replace(tmp, path)
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise


class RecordingWriter:
    """A Rerun ``.rrd`` written in parts (one per run of a long series), renamed when closed.

    Memory stays flat however many parts are appended: each part is sent and forgotten. The
    default blueprint is planned from the first part (later parts log the same entities). The file
    is written under a temporary name next to ``path``; :meth:`close` renames it, :meth:`abort`
    removes it, so a reader never sees a half-written file.

    Parameters
    ----------
    path : path-like
        Output file (``.rrd``); its folder must exist. Overwritten when closed.
    recording_name, application_id, pressure_range_pa, wear_z_scale
        As for :func:`write_recording`.
    """

    def __init__(self, path: str | os.PathLike, *, recording_name: str = "lft_twin", application_id: str = "lft_twin",
                 pressure_range_pa: tuple[float, float] = PRESSURE_RANGE_PA, wear_z_scale: float = WEAR_Z_SCALE):
        self.path = pathlib.Path(path)
        if not np.isfinite(wear_z_scale):
            raise RecordingError(f"wear_z_scale = {wear_z_scale!r} must be finite")
        pressure_colormap(np.zeros(0), pressure_range_pa)  # validates the range before any writing
        self.recording_name = recording_name
        self.application_id = application_id
        self.pressure_range_pa = pressure_range_pa
        self.wear_z_scale = wear_z_scale
        self._file = None  # the atomic_recording context, entered with the first part
        self._rec = None

    def append(self, series: SeriesLog, poses: PoseLog | None = None, patch: PatchLog | None = None,
               runs: Sequence[RunSummary] = ()) -> None:
        """Log one part (the runs' figures at their end times; see :func:`write_recording`)."""
        import rerun as rr
        import rerun.blueprint as rrb

        if self._file is None:
            # The sink (with the blueprint) must be set before logging; the blueprint lists only
            # views of entities the records will fill.
            planned = _planned_entities(rr, series, poses, patch, runs)
            self._file = atomic_recording(self.path, application_id=self.application_id,
                                          recording_name=self.recording_name,
                                          default_blueprint=_blueprint(rrb, planned))
            self._rec = _StaticOnce(self._file.__enter__())
        rec = self._rec
        _log_signals(rec, rr, series)
        _log_runs(rec, rr, runs, series, patch)
        if poses is not None:
            _log_poses(rec, rr, poses)
        if patch is not None:
            _log_patch(rec, rr, patch, self.pressure_range_pa, self.wear_z_scale)

    def close(self) -> pathlib.Path:
        """Flush, and rename the file into place; returns its path (an empty recording if nothing
        was appended)."""
        if self._file is None:
            self.append(SeriesLog(np.zeros(0), {}))
        file, self._file = self._file, None
        file.__exit__(None, None, None)
        return self.path

    def abort(self) -> None:
        """Stop and remove the partial file."""
        if self._file is not None:
            file, self._file = self._file, None
            err = RecordingError("recording aborted")
            try:
                file.__exit__(type(err), err, None)
            except RecordingError:
                pass


class _StaticOnce:
    """A recording stream that sends each entity's static data once: a streamed series appends
    its logs run by run, and its static parts (series names, the rig's boxes, the patch's node
    positions, the state names) are the same every run."""

    def __init__(self, rec: Any):
        self._rec = rec
        self._static: set[tuple[str, str]] = set()  # (entity, archetype) sent

    def log(self, entity: str, *args: Any, static: bool = False, **kwargs: Any) -> None:
        if static:
            key = (entity, type(args[0]).__name__ if args else "")
            if key in self._static:
                return
            self._static.add(key)
        self._rec.log(entity, *args, static=static, **kwargs)

    def send_columns(self, *args: Any, **kwargs: Any) -> None:
        self._rec.send_columns(*args, **kwargs)


def _planned_entities(rr: Any, series: SeriesLog, poses: PoseLog | None, patch: PatchLog | None,
                      runs: Sequence[RunSummary]) -> set[str]:
    """Entity paths that will hold data (for the blueprint; mirrors the ``_log_*`` functions)."""
    out = {f"signals/{g}" for g, members in SIGNAL_GROUPS.items()
           if any(s in series.signals for s, _ in members)}
    out |= {f"signals/extra/{rr.escape_entity_path_part(s)}" for s in series.signals if s not in SIGNALS}
    if runs:
        out |= {"runs/mass_loss_mg", "runs/mean_cof", "runs/normal_rms_error_n", "runs/run_in"}
        if not all(np.isnan(r.scale_mass_g) for r in runs):
            out.add("runs/scale_mass_g")
    if poses is not None:
        out.add("rig")
    if patch is not None:
        if np.size(patch.t_s):
            out |= {"patch/pressure", "patch/peak_pressure"}
        if np.size(patch.run_end_t_s):
            out |= {"patch/wear_profile", "patch/wear_max_um"}
    return out


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------
def _list_column_to_plain(col: Any) -> Any:
    """One list-typed arrow column -> :class:`_Uniform` (fast path) or a list of per-row values
    (ndarray, list of str, or None)."""
    import pyarrow as pa

    if isinstance(col, pa.ChunkedArray):
        col = col.combine_chunks()
    if not (pa.types.is_list(col.type) or pa.types.is_large_list(col.type)):
        return [np.asarray(v) if v is not None else None for v in col.to_pylist()]
    n = len(col)
    if n == 0:
        return []
    col = col.cast(pa.list_(col.type.value_type)) if pa.types.is_large_list(col.type) else col
    offsets = col.offsets.to_numpy()
    valid = col.is_valid().to_numpy(zero_copy_only=False)
    values = col.values  # un-sliced child array; offsets index into it
    vt = values.type
    if pa.types.is_fixed_size_list(vt) and pa.types.is_primitive(vt.value_type):
        flat = values.flatten().to_numpy(zero_copy_only=False).reshape(-1, vt.list_size)
    elif pa.types.is_primitive(vt) or pa.types.is_boolean(vt):
        flat = values.to_numpy(zero_copy_only=False)
    else:
        flat = values.to_pylist()
    lengths = np.diff(offsets)
    if isinstance(flat, np.ndarray) and valid.all() and np.all(lengths == lengths[0]):
        # Fast path (every row the same number of instances): one reshape, no per-row slicing.
        k = int(lengths[0])
        block = flat[offsets[0]:offsets[0] + n * k]
        return _Uniform(block.reshape((n, k) + flat.shape[1:]))
    out: list = []
    for i in range(n):
        if not valid[i]:
            out.append(None)
        else:
            out.append(flat[offsets[i]:offsets[i + 1]])
    return out


class _Uniform:
    """Rows of one list column already stacked into an ndarray of shape (n, k, ...)."""

    __slots__ = ("array",)

    def __init__(self, array: np.ndarray) -> None:
        self.array = array

    def rows(self) -> list:
        return list(self.array)


def _stack(parts: list) -> Any:
    """Join per-chunk parts (:class:`_Uniform` or lists of rows) into one ndarray when every row is
    an array of one shape; else return the list of rows."""
    arrays = [p.array for p in parts if isinstance(p, _Uniform)]
    if len(arrays) == len(parts) and arrays and len({a.shape[1:] for a in arrays}) == 1:
        return np.concatenate(arrays) if len(arrays) > 1 else arrays[0]
    rows: list = []
    for p in parts:
        rows.extend(p.rows() if isinstance(p, _Uniform) else p)
    if rows and all(isinstance(r, np.ndarray) for r in rows) and len({r.shape for r in rows}) == 1:
        return np.stack(rows)
    return rows


def read_recording(path: str | os.PathLike, *, store: str = "recording") -> dict[str, dict]:
    """Read an ``.rrd`` file back into plain numpy / Python values (uses ``rerun.chunk.RrdReader``).

    Parameters
    ----------
    path : path-like
        The ``.rrd`` file.
    store : {"recording", "blueprint"}
        Which store of the file to read (the first one of that kind).

    Returns
    -------
    dict of str to dict
        One entry per entity path, keyed as rerun spells it (leading ``/``, e.g.
        ``"/signals/normal_load"``), each a dict with:

        ``"timelines"`` : dict of str to ndarray of int64, shape (n,)
            Temporal rows' index values per timeline; duration timelines (``"sim_time"``) in
            integer nanoseconds, sequence timelines (``"run"``) as the integers logged. A timeline
            absent from some of the entity's chunks is filled with ``INT64_MIN`` there.
        ``"components"`` : dict of str to ndarray or list, length n
            Temporal rows per component identifier (e.g. ``"Scalars:scalars"``,
            ``"Transform3D:translation"``, ``"Points3D:colors"``), in logging order (chunks are
            sorted by their first row id). Stacked into an ndarray of shape (n, k, ...) when every
            row is an array of one shape (k instances, e.g. (n, 2) scalars, (n, N) uint32
            colours, (n, 1, 3) translations); otherwise a list with one entry per row (an ndarray,
            a list of str, or None where the row lacks that component).
        ``"static"`` : dict of str to ndarray or list
            Value of each static component (the last one logged), one row: shape (k, ...) or a
            list of str.

        Colours are rerun's packed uint32 ``0xRRGGBBAA`` (see :func:`pack_rgba`); positions,
        translations and quaternions (x, y, z, w) are float32 as rerun stores them; scalars
        float64.
    """
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    if store == "recording":
        stores = reader.recordings()
    elif store == "blueprint":
        stores = reader.blueprints()
    else:
        raise ValueError(f"store = {store!r}, expected 'recording' or 'blueprint'")
    if not stores:
        raise RecordingError(f"{path}: no {store} store in the file")

    temporal: dict[str, list[tuple[bytes, Any]]] = {}
    result: dict[str, dict] = {}
    for chunk in reader.stream(store=stores[0]):
        ent = chunk.entity_path
        entry = result.setdefault(ent, {"timelines": {}, "components": {}, "static": {}})
        batch = chunk.to_record_batch()
        if chunk.is_static:
            for field, col in zip(batch.schema, batch.columns):
                kind = (field.metadata or {}).get(b"rerun:kind", b"").decode()
                if kind == "data" and len(col):
                    rows = _list_column_to_plain(col)
                    rows = rows.rows() if isinstance(rows, _Uniform) else rows
                    entry["static"][field.name] = rows[-1]
            continue
        first_row_id = batch.column(0)[0].as_py() if batch.num_rows else b""
        temporal.setdefault(ent, []).append((first_row_id, batch))

    int64_min = np.iinfo(np.int64).min
    for ent, batches in temporal.items():
        batches.sort(key=lambda item: item[0])
        entry = result[ent]
        tl_names: list[str] = []
        comp_names: list[str] = []
        for _, b in batches:
            for field in b.schema:
                kind = (field.metadata or {}).get(b"rerun:kind", b"").decode()
                if kind == "index" and field.name not in tl_names:
                    tl_names.append(field.name)
                elif kind == "data" and field.name not in comp_names:
                    comp_names.append(field.name)
        tls: dict[str, list[np.ndarray]] = {t: [] for t in tl_names}
        comps: dict[str, list] = {c: [] for c in comp_names}
        for _, b in batches:
            n = b.num_rows
            names = b.schema.names
            for t in tl_names:
                if t in names:
                    tls[t].append(b.column(t).cast("int64").to_numpy(zero_copy_only=False))
                else:
                    tls[t].append(np.full(n, int64_min, dtype=np.int64))
            for c in comp_names:
                comps[c].append(_list_column_to_plain(b.column(c)) if c in names else [None] * n)
        entry["timelines"] = {t: np.concatenate(v) for t, v in tls.items()}
        entry["components"] = {c: _stack(v) for c, v in comps.items()}
    return result
