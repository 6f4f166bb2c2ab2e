"""Collisions of ice bodies (paper Sec. 5: f_rigid, "the repulsive force, the frictional force and the
damping force ... [TSK07]"): a discrete-element spring-dashpot per pair of touching particles.

For particles i, j of diameter d (one voxel) at distance r < d, with n = (x_i - x_j)/r, overlap
delta = d - r and relative velocity v_ij = v_i - v_j:

    f_n = max(k delta - eta v_ij.n, 0) n                       (repulsion + damping, never pulls)
    f_t = -eta_t v_t, |f_t| <= mu |f_n|                        (viscous friction capped by Coulomb)

eta = 2 zeta sqrt(m k) with zeta the damping ratio (m: one particle's mass). The default k makes a
particle's weight compress a contact by 0.5 % of a voxel; the substep then resolves a contact
oscillation in 20 steps (model.substep_limits_s["contact"]). Ice particles collide
with rigid particles, with ice particles of other bodies (or not yet in a body), and with the faces
of the domain box (as with a half-particle there). The pair force is antisymmetric, so body-body
contacts conserve momentum.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .params import ICE, RIGID, Params

wp.set_module_options({"enable_backward": False})


G_REF = 9.81  # [m/s^2] load used for the default stiffness, also in zero gravity
DEFAULT_SAG = 0.005  # default static overlap under one particle's weight, as a fraction of d


def particle_mass(scene) -> float:
    return scene.materials.ice.density_kg_m3 * scene.voxel_size_m**3


def contact_stiffness(scene) -> float:
    """Normal spring per particle pair [N/m]. Unset: one particle's weight compresses a contact by
    0.5 % of d, so a resting block of N^3 particles (N^2 contacts) sinks ~0.5 % N of a voxel."""
    if scene.contact.stiffness_n_m is not None:
        return scene.contact.stiffness_n_m
    return particle_mass(scene) * G_REF / (DEFAULT_SAG * scene.voxel_size_m)


def contact_substep_limit(scene) -> float:
    """A contact oscillation (period 2 pi sqrt(m/k)) resolved over 20 substeps."""
    return 2.0 * 3.141592653589793 / 20.0 * (particle_mass(scene) / contact_stiffness(scene)) ** 0.5


@wp.struct
class ContactParams:
    diameter: float  # [m]
    k: float  # [N/m]
    eta: float  # [N s/m]
    eta_t: float  # [N s/m]
    mu: float


@wp.func
def dem_pair(xij: wp.vec3, vij: wp.vec3, c: ContactParams) -> wp.vec3:
    """Force on i from j [N]; xij = x_i - x_j, vij = v_i - v_j."""
    r = wp.length(xij)
    if r >= c.diameter or r < 1.0e-9:
        return wp.vec3(0.0)
    return dem_contact(xij / r, r, vij, c)


@wp.func
def dem_face(xij: wp.vec3, vij: wp.vec3, n: wp.vec3, c: ContactParams) -> wp.vec3:
    """Contact with the flat face (outward normal n, along a lattice axis) of rigid particle j.

    Only the ice particle whose lateral position lies in j's face cell (half-open, so exactly one
    cell of a flat face) touches it, at the gap measured along n: the face is flat to a sliding
    block, where sphere-sphere contacts would make a lattice of bumps that interlock two voxel
    surfaces (a block on a 20 degree slope with mu = 0 did not slide)."""
    s = wp.dot(xij, n)
    if s <= 0.0 or s >= c.diameter:
        return wp.vec3(0.0)
    lat = xij - s * n
    h = 0.5 * c.diameter
    for k in range(3):
        if wp.abs(n[k]) < 0.5 and (lat[k] < -h or lat[k] >= h):
            return wp.vec3(0.0)
    return dem_contact(n, s, vij, c)


@wp.func
def dem_contact(n: wp.vec3, r: float, vij: wp.vec3, c: ContactParams) -> wp.vec3:
    vn = wp.dot(vij, n)
    fn = wp.max(c.k * (c.diameter - r) - c.eta * vn, 0.0)
    vt = vij - vn * n
    ft = -c.eta_t * vt
    ftn = wp.length(ft)
    cap = c.mu * fn
    if ftn > cap:
        ft = ft * (cap / ftn)
    return fn * n + ft


@wp.func
def wall_contact(x: wp.vec3, v: wp.vec3, lo: wp.vec3, hi: wp.vec3, c: ContactParams) -> wp.vec3:
    """The six faces of the domain box, each as a fixed particle mirrored half a diameter beyond."""
    f = wp.vec3(0.0)
    for k in range(3):
        e = wp.vec3(0.0)
        e[k] = 1.0
        f += dem_pair(e * (x[k] - lo[k] + 0.5 * c.diameter), v, c)
        f += dem_pair(-e * (hi[k] - x[k] + 0.5 * c.diameter), v, c)
    return f


@wp.kernel
def ice_contacts(grid: wp.uint64, p: Params, c: ContactParams, x: wp.array[wp.vec3], v: wp.array[wp.vec3],
                 phase: wp.array[wp.int32], slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3],
                 f_contact: wp.array[wp.vec3]):
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    s_i = slot[i]
    if phase[i] != ICE or s_i < 0:
        f_contact[i] = wp.vec3(0.0)
        return
    xi = x[i]
    vi = v[i]
    f = wall_contact(xi, vi, p.domain_lo, p.domain_hi, c)
    for j in wp.hash_grid_query(grid, xi, 1.5 * c.diameter):
        if j != i:
            ph = phase[j]
            if ph == RIGID:
                n = face_normal[j]
                if wp.dot(n, n) > 0.5:
                    f += dem_face(xi - x[j], vi - v[j], n, c)
                else:
                    f += dem_pair(xi - x[j], vi - v[j], c)  # edges, corners, curved walls
            elif ph == ICE and slot[j] != s_i:
                f += dem_pair(xi - x[j], vi - v[j], c)
    f_contact[i] = f


def rigid_face_normals(ijk: np.ndarray, object_id: np.ndarray, is_rigid: np.ndarray) -> np.ndarray:
    """Outward unit normal along a lattice axis for rigid particles on a flat face of their object,
    zero elsewhere (inside, on edges and corners). From the voxel lattice: the normal points away
    from the object's occupied neighbours (26-neighbourhood); it is a face normal when one axis
    carries >= 90 % of it."""
    n = len(ijk)
    out = np.zeros((n, 3), np.float32)
    idx = np.nonzero(is_rigid)[0]
    if len(idx) == 0:
        return out
    o = ijk[idx].astype(np.int64) + (1 << 20)
    keys = (object_id[idx].astype(np.int64) << 63 - 8) ^ ((o[:, 0] << 42) | (o[:, 1] << 21) | o[:, 2])
    order = np.argsort(keys)
    sk = keys[order]
    acc = np.zeros((len(idx), 3))
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                if dx == dy == dz == 0:
                    continue
                q = o + [dx, dy, dz]
                qk = (object_id[idx].astype(np.int64) << 63 - 8) ^ ((q[:, 0] << 42) | (q[:, 1] << 21) | q[:, 2])
                pos = np.searchsorted(sk, qk)
                hit = (pos < len(sk)) & (sk[np.minimum(pos, len(sk) - 1)] == qk)
                acc[hit] -= [dx, dy, dz]
    norm = np.linalg.norm(acc, axis=1)
    ok = norm > 1e-9
    unit = np.zeros_like(acc)
    unit[ok] = acc[ok] / norm[ok, None]
    axis = np.argmax(np.abs(unit), axis=1)
    face = ok & (np.abs(unit[np.arange(len(idx)), axis]) >= 0.9)
    snapped = np.zeros_like(acc)
    snapped[face, axis[face]] = np.sign(unit[face, axis[face]])
    out[idx] = snapped
    return out
