"""The contact patch: the sample's bottom face as a grid of nodes on a Winkler bed (chapter 5).

Each node i has its own area A_i, penetration, pressure, sliding speed, friction stress and wear
depth. Its normal stiffness and damping come from the material: a layer of thickness t and
compression modulus E on area A_i is a spring k_i = E A_i / t (the Winkler reading of the sample:
each column of rubber compresses independently). The bed's damping is set from a damping ratio on
the whole bed with the mass that presses on it. The fast path is :mod:`lft_twin.contact.kernel`;
:func:`patch_forces` here is the readable reference the tests hold the kernel to.

Rounded edges (3.2.4 fix 3): nodes within ``edge_radius`` of the leading or trailing edge are
raised by the circular profile ``r - sqrt(r^2 - (r - d)^2)`` (d: distance from the edge).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lft_twin.errors import check_range


@dataclass(frozen=True)
class PatchParams:
    """Contact-patch discretisation and limits.

    Attributes
    ----------
    nx, ny : int
        Nodes along x (sliding) and y; the issue asks for at least 16 x 16 by default.
    friction_v_reg_m_per_s : float
        Regularisation speed of friction, m/s: below it friction is viscous, F = F_c v / v_reg
        (the explicit v -> 0 limit; assumed 0.1 mm/s, 50 times below the slowest DOE speed).
    damping_ratio : float or None
        Damping ratio of the bed, 1; ``None`` takes the material's ``bed_damping_ratio``.
    friction_memory_length_m : float
        Slip distance over which a node's friction adapts to a new sliding speed, m (assumed
        0.5 mm: a few particle sizes of P120 sandpaper (125 um), the size of the contact clusters
        that must be renewed; it no longer changes the results measurably since the friction acts
        along the track, see :class:`lft_twin.components.FrictionLawComponent`; 0 switches the
        memory off).
    max_penetration_m : float
        Stability bound: a node deeper than this stops the run, m (assumed 3 mm, 40 % strain).
    max_pressure_pa : float
        Stability bound on node pressure, Pa (assumed 50 MPa, far above any physical LFT load).
    """

    nx: int = 16
    ny: int = 16
    friction_v_reg_m_per_s: float = 1e-4
    damping_ratio: float | None = None
    friction_memory_length_m: float = 5e-4
    max_penetration_m: float = 3e-3
    max_pressure_pa: float = 50e6

    def __post_init__(self):
        check_range("patch.nx", self.nx, 2, 200)
        check_range("patch.ny", self.ny, 1, 200)
        check_range("patch.friction_v_reg_m_per_s", self.friction_v_reg_m_per_s, 1e-6, 0.1, unit="m/s")
        check_range("patch.friction_memory_length_m", self.friction_memory_length_m, 0.0, 0.01, unit="m")
        if self.damping_ratio is not None:
            check_range("patch.damping_ratio", self.damping_ratio, 0.0, 5.0)


@dataclass(frozen=True)
class NodeGrid:
    """Node positions of the bottom face in the sample frame.

    Attributes
    ----------
    local_m : ndarray, shape (N, 3)
        Node positions (x, y, z) in the sample body frame, z including the edge rounding, m.
    area_m2 : ndarray, shape (N,)
        Area of each node's cell, m^2.
    shape : (int, int)
        (nx, ny); node index ``i * ny + j``.
    """

    local_m: np.ndarray
    area_m2: np.ndarray
    shape: tuple[int, int]

    @property
    def n(self) -> int:
        """Number of nodes."""
        return self.local_m.shape[0]


def make_grid(length_m: float, width_m: float, thickness_m: float, nx: int, ny: int,
              edge_radius_m: float = 0.0) -> NodeGrid:
    """Cell-centred grid of ``nx * ny`` nodes on the bottom face (z = -t/2 in the sample frame)."""
    dx = length_m / nx
    dy = width_m / ny
    xs = (np.arange(nx) + 0.5) * dx - length_m / 2
    ys = (np.arange(ny) + 0.5) * dy - width_m / 2
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    Z = np.full_like(X, -thickness_m / 2)
    if edge_radius_m > 0:
        r = edge_radius_m
        d = length_m / 2 - np.abs(X)  # distance from the nearer of the leading/trailing edges
        inside = d < r
        Z[inside] += r - np.sqrt(r * r - (r - d[inside]) ** 2)
    local = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    return NodeGrid(np.ascontiguousarray(local), np.full(nx * ny, dx * dy), (nx, ny))


def bed_coefficients(grid: NodeGrid, modulus_pa: float, thickness_m: float, damping_ratio: float,
                     pressing_mass_kg: float) -> tuple[np.ndarray, np.ndarray]:
    """Node stiffness k_i = E A_i / t (N/m) and damping c_i (N s/m) with the bed's damping ratio.

    c_total = 2 zeta sqrt(k_total m), shared in proportion to area.
    """
    k = modulus_pa * grid.area_m2 / thickness_m
    k_total = float(k.sum())
    c_total = 2.0 * damping_ratio * np.sqrt(k_total * pressing_mass_kg)
    c = c_total * grid.area_m2 / grid.area_m2.sum()
    return k, c


def surface_height(x_m: np.ndarray, regions) -> np.ndarray:
    """Surface height under world x, m (-1e9 where there is no surface)."""
    z = np.full(np.shape(x_m), -1.0e9)
    done = np.zeros(np.shape(x_m), bool)
    for x0, x1, zs in regions:
        inside = (x_m >= x0) & (x_m <= x1) & ~done
        z[inside] = zs
        done |= inside
    return z


def patch_forces(pos_m, rot, com_m, v_lin_m_per_s, omega_rad_s, ref_point_m, grid: NodeGrid, wear_depth_m,
                 k_n_per_m, c_n_s_per_m, regions):
    """Reference implementation of the node bed (numpy, readable).

    Parameters
    ----------
    pos_m : (3,) sample body origin, world, m.
    rot : (3, 3) sample body rotation (body -> world).
    com_m : (3,) sample body centre of mass, world, m (the moment is taken about it).
    v_lin_m_per_s : (3,) linear velocity of the point ``ref_point_m``, m/s.
    omega_rad_s : (3,) angular velocity, rad/s.
    ref_point_m : (3,) point at which ``v_lin_m_per_s`` is given, world, m.
    grid, wear_depth_m, k_n_per_m, c_n_s_per_m : node data (wear raises the node, m).
    regions : iterable of (x0_m, x1_m, z_m).

    Returns
    -------
    force_n : (3,) normal resultant (z only), N.
    torque_nm : (3,) its moment about ``com_m``, N m.
    pressure_pa : (N,) node pressures, Pa.
    penetration_m : (N,) node penetrations (negative: clear), m.
    """
    local = grid.local_m.copy()
    local[:, 2] += wear_depth_m
    world = pos_m + local @ np.asarray(rot).T
    zs = surface_height(world[:, 0], regions)
    pen = zs - world[:, 2]
    v = v_lin_m_per_s + np.cross(omega_rad_s, world - ref_point_m)
    f = np.where(pen > 0, k_n_per_m * pen - c_n_s_per_m * v[:, 2], 0.0)
    f = np.maximum(f, 0.0)
    fz = np.zeros((grid.n, 3))
    fz[:, 2] = f
    torque = np.cross(world - com_m, fz).sum(axis=0)
    return np.array([0.0, 0.0, f.sum()]), torque, f / grid.area_m2, pen
