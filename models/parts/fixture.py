"""Inner fixture on its vertical guides, with a pitch degree of freedom (REFERENCE 3.2.4).

The sample pitched toward its leading edge during sliding: friction at the contact plane and the
pull above it make a moment that the fixture's guides resist only through their pitch compliance.
The two designs differ in that stiffness: the original two-guide fixture, and the modified fixture
with four linear bearings (4 MGN7C + 2 MGN5H) that restricts the moment. The hinge is at the fixture
centre; positive pitch turns the leading edge (+x, the sliding direction) down.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco

from lft_twin.errors import check_range

from .base import PartBuild, add_box, new_spec
from .layout import RigLayout


@dataclass(frozen=True)
class FixtureParams:
    """Inner fixture.

    Attributes
    ----------
    design : str
        Name shown in reports.
    pitch_stiffness_n_m_per_rad : float
        Pitch stiffness of the guide arrangement, N m/rad (assumed: see the two designs).
    pitch_damping_ratio : float
        Damping ratio of the pitch mode on its stiffness, 1 (assumed 1.0: the rubber sample's shear
        hysteresis, G'' A L^2 / (t omega) with loss tangent about 0.5 at 100 Hz, is of the order of
        critical damping for this small fixture). It was raised from 0.05 against a 40 Hz pitch
        stick-slip that turned out to be an artefact of the friction's direction
        (``docs/low_speed_stick_slip.md``); with the friction along the track, 0.05 and 1.0 give the
        same run (quickstart at 100 mm/s, 8 x 8 nodes: friction 191.5 +- 1.13 N and pitch
        25.31 +- 0.19 mrad both): the contact bed's damping dominates the pitch mode.
    mass_kg : float
        Fixture mass, kg (assumed: small aluminium part, 0.3 kg).
    max_sample_thickness_m : float
        Thickest sample the pocket and the stroke accept, m (assumed 12 mm).
    pitch_pivot_z_m : float
        Height of the pitch hinge in the fixture frame, m (0: the fixture centre, where the guides
        hold it and the carriage's pull enters; -0.018 puts it on the contact plane of a nominal
        sample, where the friction has no lever). The pitch stiffness of either guide arrangement
        (3.2.4 fix 1) from the bearings' ratings: :mod:`lft_twin.pitch.bearings`.
    pitch_armature_kg_m2 : float
        Armature added to the pitch dof, kg m^2 (0; numerical: a guide arrangement stiffer than about
        1000 N m/rad on the 0.3 kg fixture would put the pitch mode above the 0.5 ms timestep's limit; the armature lowers the
        mode, the quasi-static tilt M / k is unchanged; :mod:`lft_twin.pitch.variants` sizes it).
    flexure_stiffness_n_m_per_rad : float
        Tilt stiffness of the rubber's free height between the clamp and the contact face, N m/rad
        (0: the sample is rigid in the fixture, as in the default scenes). A hinge ``rubber_tilt``
        carries it (3.2.4 fix 2: the clamped area sets the free height; see
        :func:`lft_twin.pitch.variants.rubber_flexure`).
    flexure_depth_below_mount_m : float
        Depth of that hinge below the sample's top face (the mount), m: the equivalent hinge of a
        free height h_f clamped to depth c sits h_f / 2 above the contact face, at c + h_f / 2.
    flexure_armature_kg_m2 : float
        Armature of the flexure dof, kg m^2 (numerical, required with a flexure: the 6 g sample's
        own inertia, ~4e-7 kg m^2, would put the mode and the node bed's explicit damping far above
        the timestep's limit).
    flexure_damping_ratio : float
        Damping ratio of the flexure on its armature, 1 (assumed 1.0 as the pitch hinge's).
    """

    design: str = "original_two_guide"
    pitch_stiffness_n_m_per_rad: float = 100.0
    pitch_damping_ratio: float = 1.0
    mass_kg: float = 0.3
    max_sample_thickness_m: float = 0.012
    pitch_pivot_z_m: float = 0.0
    pitch_armature_kg_m2: float = 0.0
    flexure_stiffness_n_m_per_rad: float = 0.0
    flexure_depth_below_mount_m: float = 0.0
    flexure_armature_kg_m2: float = 0.0
    flexure_damping_ratio: float = 1.0

    def __post_init__(self):
        check_range("fixture.pitch_stiffness_n_m_per_rad", self.pitch_stiffness_n_m_per_rad, 0.1, 1e6,
                    unit="N m/rad")
        check_range("fixture.mass_kg", self.mass_kg, 0.01, 10.0, unit="kg")
        check_range("fixture.pitch_pivot_z_m", self.pitch_pivot_z_m, -0.05, 0.05, unit="m")
        check_range("fixture.pitch_armature_kg_m2", self.pitch_armature_kg_m2, 0.0, 1.0, unit="kg m2")
        check_range("fixture.flexure_stiffness_n_m_per_rad", self.flexure_stiffness_n_m_per_rad, 0.0, 1e6,
                    unit="N m/rad")
        check_range("fixture.flexure_depth_below_mount_m", self.flexure_depth_below_mount_m, 0.0,
                    self.max_sample_thickness_m, unit="m")
        check_range("fixture.flexure_armature_kg_m2", self.flexure_armature_kg_m2, 0.0, 1.0, unit="kg m2")
        check_range("fixture.flexure_damping_ratio", self.flexure_damping_ratio, 0.0, 10.0)
        if self.flexure_stiffness_n_m_per_rad > 0 and self.flexure_armature_kg_m2 <= 0:
            check_range("fixture.flexure_armature_kg_m2", self.flexure_armature_kg_m2, 0.0, 1.0, lo_open=True,
                        unit="kg m2 (a flexure needs an armature: the sample alone is ~4e-7 kg m2)")


#: Original design: two vertical guides; pitch stiffness assumed 100 N m/rad (a moment of 3.5 N m,
#: 190 N friction 18 mm above the contact, tilts it by about 1.8 degrees: the wedge of Fig 3-22).
FIXTURE_ORIGINAL = FixtureParams()
#: Modified design: four linear bearings (4 MGN7C + 2 MGN5H); assumed 6 times stiffer in pitch.
FIXTURE_FOUR_BEARING = FixtureParams(design="four_bearing", pitch_stiffness_n_m_per_rad=600.0, mass_kg=0.35)


def build_fixture(p: FixtureParams, layout: RigLayout) -> PartBuild:
    """Fixture body with its pitch hinge; provides the sample mount and the load-cell site."""
    s = new_spec()
    hx, hy, hz = layout.fixture_half_m
    b = s.worldbody.add_body(name="body", pos=[0.0, 0.0, -hz])
    inertia_y = p.mass_kg * (hx * hx + hz * hz) / 3.0  # solid box about its centre, kg m^2
    j = b.add_joint(name="pitch", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0],
                    pos=[0.0, 0.0, p.pitch_pivot_z_m])
    j.stiffness = [p.pitch_stiffness_n_m_per_rad, 0.0, 0.0]
    j.armature = p.pitch_armature_kg_m2
    j.damping = [2.0 * p.pitch_damping_ratio * (p.pitch_stiffness_n_m_per_rad
                                                * (inertia_y + p.pitch_armature_kg_m2)) ** 0.5, 0.0, 0.0]
    add_box(b, (hx, hy, hz), mass_kg=p.mass_kg, rgba="aluminium", name="body")
    b.add_site(name="load_cell", pos=[0.0, 0.0, hz])
    # The sample mount is the pocket bottom (the sample's top face), so a thicker sample protrudes more.
    mount_z = layout.sample_center_in_fixture_m + 0.5 * layout.nominal_sample_thickness_m
    holder = b
    info_flexure = {}
    if p.flexure_stiffness_n_m_per_rad > 0:
        # the rubber's free height as a hinge at its equivalent point (see FixtureParams); the body
        # is massless but for a token mass, its dof's inertia is the armature
        holder = b.add_body(name="free_rubber", pos=[0.0, 0.0, mount_z - p.flexure_depth_below_mount_m])
        holder.mass = 1e-6
        holder.inertia = [1e-12, 1e-12, 1e-12]
        fj = holder.add_joint(name="rubber_tilt", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0])
        fj.stiffness = [p.flexure_stiffness_n_m_per_rad, 0.0, 0.0]
        fj.armature = p.flexure_armature_kg_m2
        fj.damping = [2.0 * p.flexure_damping_ratio * (p.flexure_stiffness_n_m_per_rad
                                                       * p.flexure_armature_kg_m2) ** 0.5, 0.0, 0.0]
        mount_z = p.flexure_depth_below_mount_m
        info_flexure = {"flexure_joint": "rubber_tilt"}
    holder.add_site(name="sample_mount", pos=[0.0, 0.0, mount_z])
    return PartBuild(s, {"sample_mount": "sample_mount"},
                     info={"pitch_joint": "pitch", "load_cell_site": "load_cell", "design": p.design,
                           "max_sample_thickness_m": p.max_sample_thickness_m,
                           "pitch_inertia_kg_m2": inertia_y} | info_flexure)
