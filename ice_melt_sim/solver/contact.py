"""Collisions of ice bodies (paper Sec. 5: f_rigid, "the repulsive force, the frictional force and the
damping force ... [TSK07]"): a discrete-element spring-dashpot per pair of touching particles.

For particles i, j of diameter d (one voxel) at distance r < d, with n = (x_i - x_j)/r, overlap
delta = d - r and relative velocity v_ij = v_i - v_j:

    f_n = max(k delta - eta v_ij.n, 0) n                       (repulsion + damping, never pulls)
    ice-ice:    f_t = -eta_t v_t, |f_t| <= mu |f_n|            (viscous friction capped by Coulomb)
    ice-rigid:  f_t = -k_t xi - eta_t v_t, |f_t| <= mu |f_n|   (with a tangential spring xi: static friction)

eta = 2 zeta sqrt(m k) with zeta the damping ratio (m: one particle's mass). The default k makes a
particle's weight compress a contact by `contact.sag_fraction` (0.5 %) of a voxel; the substep then
resolves a contact oscillation in 20 steps (model.substep_limits_s["contact"]).

`contact.stiffness_scaling: body` (an option; `particle` is the default) shares N k among the n contacts a body of N
particles has this substep (k N / n and eta N / n each, count_contacts first): every body, one
particle or many, then rests on a total stiffness N k with the sag of one particle (m g / k),
oscillates as one particle does (sqrt(k / m), so the substep limit fits every body) and keeps the
damping ratio zeta. With the same k per pair (`particle`) a body N voxels tall sags sag_fraction
x N of a voxel and its contact mode is sqrt(n / N) slower, and damped sqrt(n / N) less, than the
single particle the limit is set for. With body scaling a softer k (a larger sag_fraction) is a
plain trade: every body sags that much, and the limit grows as sqrt(sag_fraction). Ice particles collide with rigid
particles (static objects and the kinematic colliders, whose friction and restitution are their
own), with ice particles of other bodies (or not yet in a body), and with the faces of the domain
box (as with a half-particle there). The pair force is antisymmetric, so body-body contacts
conserve momentum, and what a collider receives is exactly minus what it gives.

Interior particles skip both passes (``find_interior``, after each relabelling): an ice particle
whose six lattice faces are covered by ice of its own body can touch nothing else unless that
thing overlaps one of the six by 0.08 d or more (a point within d of the particle is within
0.919 d of the nearest of them, the worst case being the (1,1,1) direction), far past the 0.005 d
of a resting contact; in any contact short of that its terms are exactly zero, so the skip
changes no result. A face neighbour that melts (or freezes again elsewhere: its phase is all that
is read) ends the skip at once, before the next relabelling finds the new surface. In a body N
voxels across all but ~6/N of the particles are interior (the paper's 236k-particle dragon: most).
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from .neighbour_lanes import LANES, append, block_count, cell_point, lane_run, query_box_in
from .params import ICE, RIGID, Params

wp.set_module_options({"enable_backward": False})


G_REF = 9.81  # [m/s^2] load used for the default stiffness, also in zero gravity


def particle_mass(scene) -> float:
    return scene.materials.ice.density_kg_m3 * scene.voxel_size_m**3


def contact_stiffness(scene) -> float:
    """Normal spring per particle pair [N/m], before any scaling by body. Unset: one particle's
    weight compresses a contact by sag_fraction of d (with stiffness_scaling: body, so does every
    body's own weight; with particle a resting block of N^3 particles on N^2 contacts sinks N times
    that)."""
    if scene.contact.stiffness_n_m is not None:
        return scene.contact.stiffness_n_m
    return particle_mass(scene) * G_REF / (scene.contact.sag_fraction * scene.voxel_size_m)


TANGENTIAL_STIFFNESS_RATIO = 2.0 / 7.0  # k_t / k, the usual linear-DEM choice (Cundall & Strack)


def critical_damping(scene) -> float:
    """2 sqrt(m k) of one particle contact [N s/m]; damping ratios scale it."""
    return 2.0 * math.sqrt(particle_mass(scene) * contact_stiffness(scene))


def contact_substep_limit(scene) -> float:
    """A contact oscillation (period 2 pi sqrt(m/k)) resolved over 20 substeps."""
    return 2.0 * 3.141592653589793 / 20.0 * (particle_mass(scene) / contact_stiffness(scene)) ** 0.5


# --- where a contact can begin (solver.contact_limit: when_near) ---------------------------------
# The contact springs' substep limit resolves a contact's oscillation; a step in which no free
# body can touch anything needs none. contact_threat decides that once a step, on the device, at
# the step's start, for every particle of a free body against every possible partner: rigid
# particles (static: colliders keep the limit on the host's side), ice of another body or of none,
# and the domain's faces. A pair is near where its gap closes within THREAT_SPEED_STEPS steps at
# the two speeds it has now, plus what gravity can add to each over the step (g T^2 / 2 apiece,
# T = 1.25 steps: the plan's margin): conservative, since a body in water is held by the water and
# nothing else pushes a body faster toward a solid than its fall. Two steps at its speed, with the
# plan's margin, so that the springs' substeps start in the step before the one in which it can
# touch (with 1.25 steps a body that touches late in a step had them only from that step on).
THREAT_SPEED_STEPS = 2.5
THREAT_MAX_REACH_H = 4.0  # beyond this many support radii of reach, every pair counts as near (no query)


@wp.kernel
def contact_threat(grid: wp.uint64, x: wp.array[wp.vec3], v: wp.array[wp.vec3], phase: wp.array[wp.int32],
                   slot: wp.array[wp.int32], pinned: wp.array[wp.int32], n: int, diameter: float,
                   speed_horizon_s: float, fall_horizon_s: float, g: float, lo: wp.vec3, hi: wp.vec3,
                   max_reach: float, speeds: wp.array[float], fastest: int, out: int):
    """speeds[out] = 1 where a particle of a free body can come within contact of something: its
    gap closing within speed_horizon_s at the speeds now, plus gravity's fall over fall_horizon_s
    (0 where none: zeroed before); speeds[fastest] bounds every ice particle's speed
    (dfsph.fastest_speed, the same pass before)."""
    i = wp.tid()
    if i >= n or speeds[out] > 0.0:
        return  # (one is enough: the step keeps the limit)
    s = slot[i]
    if s < 0 or phase[i] != ICE:
        return
    if pinned[s] != 0:
        return
    xi = x[i]
    vi = wp.length(v[i])
    fall = 0.5 * g * fall_horizon_s * fall_horizon_s
    own = vi * speed_horizon_s + fall
    # the domain's faces: a fixed particle half a diameter beyond each (wall_contact)
    for k in range(3):
        if xi[k] - lo[k] - 0.5 * diameter < own or hi[k] - xi[k] - 0.5 * diameter < own:
            speeds[out] = 1.0
            return
    reach = diameter + speed_horizon_s * (vi + speeds[fastest]) + 2.0 * fall
    if reach > max_reach:
        speeds[out] = 1.0
        return
    for j in wp.hash_grid_query(grid, xi, reach):
        ph = phase[j]
        if ph == RIGID or (ph == ICE and slot[j] != s):
            gap = wp.length(xi - x[j]) - diameter
            if gap < speed_horizon_s * (vi + wp.length(v[j])) + 2.0 * fall:
                speeds[out] = 1.0
                return


def eval_contact_threat(model, state, grid: wp.HashGrid, rigid, step_s: float, fall_horizon_s: float,
                        speeds: wp.array, fastest: int, out: int) -> None:
    """contact_threat over the live particles for a step of step_s (speeds[out] zeroed by the caller)."""
    p = model.params
    g = float(np.linalg.norm(model.scene.gravity_m_s2))
    wp.launch(contact_threat, dim=state.n, device=model.device, inputs=[
        grid.id, state.x, state.v, state.phase, rigid.slot, rigid.pinned, state.n, float(model.scene.voxel_size_m),
        THREAT_SPEED_STEPS * step_s, float(fall_horizon_s), g, p.domain_lo, p.domain_hi,
        THREAT_MAX_REACH_H * p.support_radius_m, speeds, fastest, out])


@wp.struct
class ContactParams:
    diameter: float  # [m]
    k: float  # [N/m]
    eta: float  # [N s/m]
    eta_t: float  # [N s/m]
    k_t: float  # tangential spring against rigid particles [N/m]
    mu: float
    per_body: int  # 1: k, k_t, eta, eta_t scaled by N / n of the body (stiffness_scaling: body)


@wp.func
def touches(r: float, d: float) -> bool:
    """Whether two particles (or a particle and a mirrored wall particle) r apart are in contact:
    closer than one diameter d, and not at the same point (no normal there)."""
    return r < d and r >= 1.0e-9


@wp.func
def dem_pair(xij: wp.vec3, vij: wp.vec3, c: ContactParams) -> wp.vec3:
    """Force on i from j [N]; xij = x_i - x_j, vij = v_i - v_j."""
    r = wp.length(xij)
    if not touches(r, c.diameter):
        return wp.vec3(0.0)
    return dem_contact(xij / r, r, vij, c)


@wp.func
def normal_magnitude(n: wp.vec3, r: float, vij: wp.vec3, c: ContactParams) -> float:
    """Spring-dashpot along n (from j to i) at centre distance r; never pulls."""
    return wp.max(c.k * (c.diameter - r) - c.eta * wp.dot(vij, n), 0.0)


@wp.func
def normal_force(n: wp.vec3, r: float, vij: wp.vec3, c: ContactParams) -> wp.vec3:
    return normal_magnitude(n, r, vij, c) * n


@wp.func
def in_face_cell(lat: wp.vec3, n_lat: wp.vec3, d: float) -> bool:
    """Whether an offset lat in the plane of a flat face (n_lat: its lattice-axis normal) lies in the
    face particle's own cell, half-open, [-d/2, d/2) on each in-plane axis: exactly one cell of a
    flat face holds any point over it."""
    h = 0.5 * d
    for k in range(3):
        if wp.abs(n_lat[k]) < 0.5 and (lat[k] < -h or lat[k] >= h):
            return False
    return True


@wp.func
def rigid_contact_geometry(xij: wp.vec3, n_lat: wp.vec3, q: wp.quat, d: float) -> wp.vec4:
    """(normal from j to i, distance along it) of ice particle i against rigid particle j; a distance
    of d or more: no contact (rigid_normal_force says how a face or a sphere is touched)."""
    if wp.dot(n_lat, n_lat) > 0.5:
        xl = wp.quat_rotate_inv(q, xij)
        s = wp.dot(xl, n_lat)
        if s <= 0.0 or s >= d:
            return wp.vec4(0.0, 0.0, 0.0, d)
        if not in_face_cell(xl - s * n_lat, n_lat, d):
            return wp.vec4(0.0, 0.0, 0.0, d)
        n = wp.quat_rotate(q, n_lat)
        return wp.vec4(n[0], n[1], n[2], s)
    r = wp.length(xij)
    if not touches(r, d):
        return wp.vec4(0.0, 0.0, 0.0, d)
    return wp.vec4(xij[0] / r, xij[1] / r, xij[2] / r, r)


@wp.func
def rigid_normal_force(xij: wp.vec3, vij: wp.vec3, n_lat: wp.vec3, q: wp.quat, c: ContactParams) -> wp.vec3:
    """Normal contact force on ice particle i from rigid particle j.

    On a flat face of its object j carries the face's outward normal n_lat along an axis of the
    lattice it was voxelised on, which is turned by q since (identity for static objects, the
    collider's rotation for colliders). Then only the ice particle whose lateral position lies in
    j's face cell (half-open, so exactly one cell of a flat face) touches it, at the gap measured
    along the normal: the face is flat to a sliding block, where sphere-sphere contacts would make
    a lattice of bumps that interlock two voxel surfaces (a block on a 20 degree slope with mu = 0
    did not slide). Edges, corners and curved walls are spheres."""
    g = rigid_contact_geometry(xij, n_lat, q, c.diameter)
    if g[3] >= c.diameter:
        return wp.vec3(0.0)
    return normal_force(wp.vec3(g[0], g[1], g[2]), g[3], vij, c)


@wp.func
def dem_contact(n: wp.vec3, r: float, vij: wp.vec3, c: ContactParams) -> wp.vec3:
    """Normal force plus viscous friction capped at mu f_n (ice-ice, domain walls)."""
    fn = normal_magnitude(n, r, vij, c)
    vt = vij - wp.dot(vij, n) * n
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


@wp.func
def wall_contact_count(x: wp.vec3, lo: wp.vec3, hi: wp.vec3, d: float) -> int:
    """How many faces of the domain box touch a particle at x (wall_contact's half-particle rule)."""
    n = int(0)
    for k in range(3):
        if touches(wp.abs(x[k] - lo[k] + 0.5 * d), d):
            n += 1
        if touches(wp.abs(hi[k] - x[k] + 0.5 * d), d):
            n += 1
    return n


INTERIOR_FACES = 6  # face neighbours of a lattice site (r_contact < sqrt(2) d: only these touch)


@wp.kernel
def find_interior(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                  slot: wp.array[wp.int32], interior_nbr: wp.array2d[wp.int32]):
    """interior_nbr[i] = the six ice particles of i's own body touching i (within r_contact, which
    on the lattice holds exactly the six face neighbours), or -1 in column 0 where i has fewer
    (or is not ice of a body): i is then on the surface and its contacts are computed."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    s_i = slot[i]
    n = int(0)
    if phase[i] == ICE and s_i >= 0:
        xi = x[i]
        for j in wp.hash_grid_query(grid, xi, p.r_contact):
            if j != i and phase[j] == ICE and slot[j] == s_i:
                r = wp.length(x[j] - xi)
                if r < p.r_contact and n < INTERIOR_FACES:
                    interior_nbr[i, n] = j
                    n += 1
    if n < INTERIOR_FACES:
        interior_nbr[i, 0] = -1


@wp.func
def is_interior(i: int, phase: wp.array[wp.int32], interior_nbr: wp.array2d[wp.int32]) -> bool:
    """Whether ice particle i's six faces are still covered by its own body (find_interior's six
    neighbours all still ice): then it touches nothing (see the module) and both passes skip it."""
    if interior_nbr[i, 0] < 0:
        return False
    for k in range(INTERIOR_FACES):
        if phase[interior_nbr[i, k]] != ICE:
            return False
    return True


@wp.func
def skips_contacts(i: int, s_i: int, phase: wp.array[wp.int32], interior_nbr: wp.array2d[wp.int32]) -> bool:
    """Whether particle i (of body slot s_i) has no contacts to compute: not ice of a body, or
    interior. One rule for both passes, so that count_contacts counts what ice_contacts scales."""
    return phase[i] != ICE or s_i < 0 or is_interior(i, phase, interior_nbr)


@wp.func
def scaled(c: ContactParams, s: float) -> ContactParams:
    """c with its springs and dashpots times s (friction's mu and the diameter unchanged)."""
    out = c
    out.k = c.k * s
    out.k_t = c.k_t * s
    out.eta = c.eta * s
    out.eta_t = c.eta_t * s
    return out


@wp.func
def body_scale(c: ContactParams, s_i: int, n_body: wp.array[wp.int32], contacts: wp.array[wp.int32]) -> float:
    """N / n of body s_i (stiffness_scaling: body), else 1: its n contacts share N particles' stiffness."""
    if c.per_body == 0 or s_i < 0:
        return 1.0
    return float(n_body[s_i]) / float(wp.max(contacts[s_i], 1))


@wp.func
def two_body_scale(c0: ContactParams, s_i: int, s_j: int, scale_i: float, n_body: wp.array[wp.int32],
                   contacts: wp.array[wp.int32], pinned: wp.array[wp.int32]) -> float:
    """The scale of a pair of bodies s_i, s_j: the smaller of their N / n, the same number from either
    side (an antisymmetric force); a pinned body does not move, so against one the free body's own."""
    scale_j = body_scale(c0, s_j, n_body, contacts)
    if pinned[s_i] != 0 and pinned[s_j] != 0:
        return 1.0
    if pinned[s_j] != 0:
        return scale_i
    if pinned[s_i] != 0:
        return scale_j
    return wp.min(scale_i, scale_j)


@wp.func
def rigid_pair_params(c: ContactParams, c0: ContactParams, cj: int, coll_mu: wp.array[float],
                      coll_eta: wp.array[float]) -> ContactParams:
    """Against a static object the body's contact parameters c (body_scale applied); against collider
    cj one spring per pair (c0, unscaled) with the collider's material (friction, restitution): a
    finger presses with its contact area times k times the squeeze, whatever the body, as the
    paper's DEM has it, and its force sensor reads that."""
    if cj >= 0:
        out = c0
        out.mu = coll_mu[cj]
        out.eta = coll_eta[cj]
        return out
    return c


@wp.func
def pair_scale(cj: int, scale_i: float) -> float:
    """The scale a rigid contact's springs take: 1 against a collider (rigid_pair_params), else the body's."""
    if cj >= 0:
        return 1.0
    return scale_i


@wp.func
def lattice_rotation(cj: int, coll_rot_rel: wp.array[wp.quat]) -> wp.quat:
    if cj >= 0:
        return coll_rot_rel[cj]
    return wp.quat_identity()


CONTACT_ROW = 8  # touching candidates kept per particle by count_contacts; more: ice_contacts queries


@wp.struct
class ContactSums:
    """What ice_contacts adds up over a particle's contacts: the force, and for the tangential
    spring the rigid contacts' normal forces (their magnitudes, vectors, relative velocities, mu
    and scales weighted by them) and whether one is a collider."""
    f: wp.vec3
    fn_sum: float
    n_sum: wp.vec3
    v_sum: wp.vec3
    mu_sum: float
    scale_sum: float
    collider: int


@wp.func
def add_contact(s: ContactSums, fj: wp.vec3, m: float, mu: float, sc: float, on_collider: bool,
                vij: wp.vec3) -> ContactSums:
    """s with one contact's terms from pair_contact added (vij = v_i - v_j)."""
    out = s
    out.f = s.f + fj
    if m > 0.0:
        out.fn_sum = s.fn_sum + m
        out.n_sum = s.n_sum + fj
        out.v_sum = s.v_sum + m * vij
        out.mu_sum = s.mu_sum + mu
        out.scale_sum = s.scale_sum + sc
        if on_collider:
            out.collider = 1
    return out


@wp.func
def pair_contact(i: int, j: int, xi: wp.vec3, vi: wp.vec3, s_i: int, scale_i: float, c: ContactParams,
                 c0: ContactParams, x: wp.array[wp.vec3], v: wp.array[wp.vec3], phase: wp.array[wp.int32],
                 slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3], collider_of: wp.array[wp.int32],
                 coll_rot_rel: wp.array[wp.quat], coll_mu: wp.array[float], coll_eta: wp.array[float],
                 n_body: wp.array[wp.int32], body_contacts: wp.array[wp.int32], pinned: wp.array[wp.int32]):
    """Ice particle i's contact with particle j: (force on i, its normal force's magnitude against a
    rigid j (0 otherwise: the tangential spring's weights), mu and scale weights, whether j is a
    collider it presses). Zero for a j it does not touch."""
    f = wp.vec3(0.0)
    m = float(0.0)
    mu = float(0.0)
    sc = float(0.0)
    on_collider = bool(False)
    ph = phase[j]
    if ph == RIGID:
        cj = collider_of[j]
        cc = rigid_pair_params(c, c0, cj, coll_mu, coll_eta)
        fn = rigid_normal_force(xi - x[j], vi - v[j], face_normal[j], lattice_rotation(cj, coll_rot_rel), cc)
        m = wp.length(fn)
        if m > 0.0:
            f = fn
            mu = m * cc.mu
            sc = m * pair_scale(cj, scale_i)
            on_collider = cj >= 0
    elif ph == ICE and slot[j] != s_i:
        cp = c
        if slot[j] >= 0:
            cp = scaled(c0, two_body_scale(c0, s_i, slot[j], scale_i, n_body, body_contacts, pinned))
        f = dem_pair(xi - x[j], vi - v[j], cp)
    return f, m, mu, sc, on_collider


@wp.func
def collider_reaction(i: int, j: int, xi: wp.vec3, vi: wp.vec3, ft: wp.vec3, fn_sum: float, c: ContactParams,
                      c0: ContactParams, x: wp.array[wp.vec3], v: wp.array[wp.vec3], phase: wp.array[wp.int32],
                      face_normal: wp.array[wp.vec3], collider_of: wp.array[wp.int32],
                      coll_pos: wp.array[wp.vec3], coll_rot_rel: wp.array[wp.quat], coll_mu: wp.array[float],
                      coll_eta: wp.array[float], coll_force: wp.array[wp.vec3d], coll_torque: wp.array[wp.vec3d],
                      coll_contacts: wp.array[wp.int32]):
    """The reaction on collider particle j of its contact with i: its normal force and its share of
    the friction ft (by normal force), summed on its collider."""
    if phase[j] == RIGID:
        cj = collider_of[j]
        if cj >= 0:
            cc = rigid_pair_params(c, c0, cj, coll_mu, coll_eta)
            fn = rigid_normal_force(xi - x[j], vi - v[j], face_normal[j], coll_rot_rel[cj], cc)
            m = wp.length(fn)
            if m > 0.0:
                fij = fn + (m / fn_sum) * ft  # on i from j
                wp.atomic_add(coll_force, cj, wp.vec3d(-fij))
                wp.atomic_add(coll_torque, cj, wp.vec3d(wp.cross(x[j] - coll_pos[cj], -fij)))
                wp.atomic_add(coll_contacts, cj, 1)


def _ice_contacts_kernel(listed: bool):
    """ice_contacts walking count_contacts' lists (listed) or querying the grid: two kernels, so
    that the one without lists is no larger than before they were kept."""

    def ice_contacts(grid: wp.uint64, p: Params, c0: ContactParams, dt: float, x: wp.array[wp.vec3],
                     v: wp.array[wp.vec3], phase: wp.array[wp.int32], slot: wp.array[wp.int32],
                     face_normal: wp.array[wp.vec3], collider_of: wp.array[wp.int32],
                     coll_pos: wp.array[wp.vec3], coll_rot_rel: wp.array[wp.quat], coll_mu: wp.array[float],
                     coll_eta: wp.array[float], n_body: wp.array[wp.int32], body_contacts: wp.array[wp.int32],
                     pinned: wp.array[wp.int32], interior_nbr: wp.array2d[wp.int32],
                     n_touching: wp.array[wp.int32], touching: wp.array2d[wp.int32], spring: wp.array[wp.vec3],
                     f_contact: wp.array[wp.vec3], coll_force: wp.array[wp.vec3d], coll_torque: wp.array[wp.vec3d],
                     coll_contacts: wp.array[wp.int32]):
        """Contact force on every ice particle of a body; reactions summed on the colliders.

        Against rigid particles (static objects and colliders) friction has a tangential spring (after
        Cundall & Strack 1979): each ice particle keeps the tangential displacement `spring` of its
        rigid contacts, f_t = -k_t xi - eta_t v_t capped at mu f_n, xi reset to the cap when it slips,
        to 0 when contact ends. Static friction then holds a block on a slope or between two fingers
        instead of letting it creep at load/eta_t. The rigid contacts of one particle share one spring
        (they are one surface, in practice one face), the relative velocity and mu weighted by their
        normal forces. Ice-ice contacts (no per-pair memory) keep the viscous, Coulomb-capped form.
        With stiffness_scaling: body every spring and dashpot is scaled by the body's N / n
        (body_contacts from count_contacts), except against colliders; a pair of two bodies takes the
        smaller of their scales (against a pinned body the free one's), so its force stays
        antisymmetric and no free body's total exceeds N k.
        The tangential spring takes the contacts' scales weighted by their normal forces, as mu.

        listed (a kernel of its own): count_contacts ran this substep and kept each particle's touching candidates
        (n_touching, touching, in the query's order); the pass walks those instead of the grid, and
        so adds the same terms in the same order (a candidate it skips adds exactly zero). A particle
        with more than a row's worth queries the grid as without the list."""
        tid = wp.tid()
        i = wp.hash_grid_point_id(grid, tid)
        s_i = slot[i]
        if skips_contacts(i, s_i, phase, interior_nbr):
            f_contact[i] = wp.vec3(0.0)
            spring[i] = wp.vec3(0.0)
            return
        xi = x[i]
        vi = v[i]
        scale_i = body_scale(c0, s_i, n_body, body_contacts)
        c = scaled(c0, scale_i)
        sums = ContactSums()
        sums.f = wall_contact(xi, vi, p.domain_lo, p.domain_hi, c)
        n_list = int(-1)  # -1: query the grid
        if wp.static(listed):
            if n_touching[i] <= touching.shape[1]:
                n_list = n_touching[i]
        if n_list >= 0:
            for k in range(n_list):
                j = touching[i, k]
                fj, m, mu, sc, on_coll = pair_contact(i, j, xi, vi, s_i, scale_i, c, c0, x, v, phase, slot, face_normal,
                                                      collider_of, coll_rot_rel, coll_mu, coll_eta, n_body,
                                                      body_contacts, pinned)
                sums = add_contact(sums, fj, m, mu, sc, on_coll, vi - v[j])
        else:
            for j in wp.hash_grid_query(grid, xi, 1.5 * c.diameter):
                if j != i:
                    fj, m, mu, sc, on_coll = pair_contact(i, j, xi, vi, s_i, scale_i, c, c0, x, v, phase, slot,
                                                          face_normal, collider_of, coll_rot_rel, coll_mu, coll_eta,
                                                          n_body, body_contacts, pinned)
                    sums = add_contact(sums, fj, m, mu, sc, on_coll, vi - v[j])
        f = sums.f
        fn_sum = sums.fn_sum
        ft = wp.vec3(0.0)
        xi_t = wp.vec3(0.0)
        if fn_sum > 0.0:
            n = wp.normalize(sums.n_sum)
            vr = sums.v_sum / fn_sum
            vt = vr - wp.dot(vr, n) * n
            xi_t = spring[i]
            xi_t = xi_t - wp.dot(xi_t, n) * n + dt * vt  # kept in the current tangent plane
            st = sums.scale_sum / fn_sum  # exactly 1 unscaled
            ft = -(c0.k_t * st) * xi_t - (c0.eta_t * st) * vt
            cap = sums.mu_sum  # sum over contacts of mu f_n
            ftn = wp.length(ft)
            if ftn > cap:
                ft = ft * (cap / ftn)
                xi_t = -ft / (c0.k_t * st)  # slipping: the spring stays at the Coulomb limit
            f += ft
        spring[i] = xi_t
        f_contact[i] = f
        if sums.collider != 0:
            if n_list >= 0:
                for k in range(n_list):
                    collider_reaction(i, touching[i, k], xi, vi, ft, fn_sum, c, c0, x, v, phase, face_normal, collider_of,
                                      coll_pos, coll_rot_rel, coll_mu, coll_eta, coll_force, coll_torque, coll_contacts)
            else:
                for j in wp.hash_grid_query(grid, xi, 1.5 * c.diameter):
                    if j != i:
                        collider_reaction(i, j, xi, vi, ft, fn_sum, c, c0, x, v, phase, face_normal, collider_of,
                                          coll_pos, coll_rot_rel, coll_mu, coll_eta, coll_force, coll_torque,
                                          coll_contacts)

    return wp.kernel(ice_contacts, module="unique")


ice_contacts = _ice_contacts_kernel(False)
ice_contacts_listed = _ice_contacts_kernel(True)


# count_contacts' rows. Few particles count contacts (the bodies' surfaces: interior ones skip,
# contact.find_interior), and one thread a particle lasts as long as its slowest walk of the grid
# (the wet spike at the paper's scale: 92 us a launch for ~22k ice, its largest kernel; NVIDIA H200,
# 2026-12-24). So the particles that count are listed (list_contacting), and where there are at most
# CONTACT_LANE_ROWS_PER_BLOCK a block, the lanes of a block share each one's cells as heat's rows do
# (heat.search_rows_by_lanes): lane l walks a run of consecutive cells of the query's box, an
# exclusive scan of the lanes' counts places their candidates in the row in the query's order,
# and the contacts are summed over the lanes. Else one thread a listed particle (the 1M-particle
# dragon's surface). Either way a row, its count and the body's contacts are the query's, entry for entry
# (on the CPU one lane walks every cell).
# (8: on an H200 on 2026-12-24 the lanes beat one thread a row at the wet spike's 4,351 listed, 1.0
# a block, 3.77 -> 0.94 ms a step, and at large_melt's 23,861, 5.7 a block, 5.4 -> 2.8 ms; heat's
# search, with more to do a row, lost to the threads at 48k rows, 11 a block)
CONTACT_LANE_ROWS_PER_BLOCK = 8
CONTACT_BLOCKS_PER_SM = 32  # one-warp blocks a multiprocessor (as heat's search)
KEPT_ROW = 16  # candidates ContactLists keeps per particle (kept_candidate); more: it queries each substep
KeptRow = wp.types.vector(length=KEPT_ROW, dtype=wp.int32)


@wp.func
def contact_candidate(i: int, j: int, xi: wp.vec3, s_i: int, d: float, x: wp.array[wp.vec3],
                      phase: wp.array[wp.int32], slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3],
                      collider_of: wp.array[wp.int32], coll_rot_rel: wp.array[wp.quat]) -> wp.vec2i:
    """(listed, counted) for candidate j of particle i: listed where ice_contacts may find a force
    (a rigid j whose contact geometry is within d, an ice j of another body that touches), counted
    where that contact is one of the body's (not a collider's: its springs stay one per pair)."""
    out = wp.vec2i(0, 0)
    if j == i:
        return out
    ph = phase[j]
    if ph == RIGID:
        cj = collider_of[j]
        g = rigid_contact_geometry(xi - x[j], face_normal[j], lattice_rotation(cj, coll_rot_rel), d)
        if g[3] < d:
            out[0] = 1
            if cj < 0:
                out[1] = 1
    elif ph == ICE and slot[j] != s_i:
        if touches(wp.length(xi - x[j]), d):
            out = wp.vec2i(1, 1)
    return out


@wp.func
def kept_candidate(i: int, j: int, xi: wp.vec3, s_i: int, d: float, skin: float, x: wp.array[wp.vec3],
                   phase: wp.array[wp.int32], slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3],
                   collider_of: wp.array[wp.int32]) -> bool:
    """Whether j may become one of i's contact_candidate pairs (listed) while neither moves more
    than skin / 2 (ContactLists.keep): contact_candidate's region grown by skin, a superset. Ice of
    another body (or of none) within d + skin; a static rigid face's slab and cell grown by skin on
    every side (the face's test is per axis of its lattice, so a relative move of skin changes each
    coordinate by at most that); a rigid sphere within d + skin; a collider's particle always (the
    lists are kept only without colliders: they move and turn)."""
    if j == i:
        return False
    ph = phase[j]
    xij = xi - x[j]
    if ph == RIGID:
        if collider_of[j] >= 0:
            return True
        n_lat = face_normal[j]
        if wp.dot(n_lat, n_lat) > 0.5:
            s = wp.dot(xij, n_lat)
            if s <= -skin or s >= d + skin:
                return False
            lat = xij - s * n_lat
            for k in range(3):
                if wp.abs(n_lat[k]) < 0.5 and wp.abs(lat[k]) >= 0.5 * d + skin:
                    return False
            return True
        return wp.length(xij) < d + skin
    if ph == ICE and slot[j] != s_i:
        return wp.length(xij) < d + skin
    return False


@wp.func
def candidate_pair(i: int, j: int, xi: wp.vec3, s_i: int, d: float, skin: float, x: wp.array[wp.vec3],
                   phase: wp.array[wp.int32], slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3],
                   collider_of: wp.array[wp.int32], coll_rot_rel: wp.array[wp.quat]) -> wp.vec2i:
    """contact_candidate (skin 0: this substep's pairs and counts), or with skin > 0 kept_candidate
    as (listed, 0): the rows ContactLists keeps over several substeps, which count nothing."""
    if skin > 0.0:
        return wp.vec2i(wp.where(kept_candidate(i, j, xi, s_i, d, skin, x, phase, slot, face_normal, collider_of),
                                 1, 0), 0)
    return contact_candidate(i, j, xi, s_i, d, x, phase, slot, face_normal, collider_of, coll_rot_rel)


@wp.kernel
def list_contacting(grid: wp.uint64, phase: wp.array[wp.int32], slot: wp.array[wp.int32],
                    interior_nbr: wp.array2d[wp.int32], ids: wp.array[wp.int32], count: wp.array[wp.int32]):
    """The particles whose contacts count_contacts counts (ids[:count[0]], emptied before)."""
    i = wp.hash_grid_point_id(grid, wp.tid())
    if not skips_contacts(i, slot[i], phase, interior_nbr):
        append(ids, count, 0, i)


@wp.func
def query_contacts(i: int, grid: wp.uint64, p: Params, d: float, skin: float, x: wp.array[wp.vec3],
                   phase: wp.array[wp.int32], slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3],
                   collider_of: wp.array[wp.int32], coll_rot_rel: wp.array[wp.quat], n_touching: wp.array[wp.int32],
                   touching: wp.array2d[wp.int32]) -> int:
    """Particle i's candidates (candidate_pair) by one query of the grid, into its row of touching
    in the query's order (n_touching[i]: how many, more than the row holds where it overflows);
    returns the contacts counted (the domain box's too; none with skin > 0)."""
    s_i = slot[i]
    xi = x[i]
    n = int(0)
    if skin == 0.0:
        n = wall_contact_count(xi, p.domain_lo, p.domain_hi, d)
    k = int(0)
    for j in wp.hash_grid_query(grid, xi, 1.5 * d):
        lc = candidate_pair(i, j, xi, s_i, d, skin, x, phase, slot, face_normal, collider_of, coll_rot_rel)
        n += lc[1]
        if lc[0] != 0:
            if k < touching.shape[1]:
                touching[i, k] = j
            k += 1
    n_touching[i] = k
    return n


@wp.kernel
def count_contacts(grid: wp.uint64, p: Params, c: ContactParams, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                   slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3], collider_of: wp.array[wp.int32],
                   coll_rot_rel: wp.array[wp.quat], ids: wp.array[wp.int32], count: wp.array[wp.int32],
                   lane_rows: int, skin: float, body_contacts: wp.array[wp.int32], n_touching: wp.array[wp.int32],
                   touching: wp.array2d[wp.int32]):
    """Contacts of each body this substep (stiffness_scaling: body): the pairs ice_contacts will
    find in touch and scale (static rigid faces and spheres, ice of other bodies, the domain box;
    not colliders, whose springs stay one per pair), by geometry alone. On the way, each
    particle's touching candidates, colliders' particles too, in the query's order (n_touching:
    how many; more than a row: ice_contacts queries again), for ice_contacts to walk instead of
    the grid: the one query of both passes (a rigid j is listed where its contact geometry is
    within d, the only case in which its force can be nonzero; an ice j where it touches).
    With skin > 0 the rows ContactLists keeps instead (kept_candidate; nothing counted).
    One thread a listed particle, where more than lane_rows are listed (else count_contacts_by_lanes)."""
    q = wp.tid()
    if count[0] <= lane_rows or q >= count[0]:
        return
    i = ids[q]
    n = query_contacts(i, grid, p, c.diameter, skin, x, phase, slot, face_normal, collider_of, coll_rot_rel,
                       n_touching, touching)
    if n > 0:
        wp.atomic_add(body_contacts, slot[i], n)


@wp.kernel
def count_contacts_by_lanes(grid: wp.uint64, p: Params, c: ContactParams, x: wp.array[wp.vec3],
                            phase: wp.array[wp.int32], slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3],
                            collider_of: wp.array[wp.int32], coll_rot_rel: wp.array[wp.quat], ids: wp.array[wp.int32],
                            count: wp.array[wp.int32], lane_rows: int, skin: float, blocks: int,
                            body_contacts: wp.array[wp.int32], n_touching: wp.array[wp.int32],
                            touching: wp.array2d[wp.int32]):
    """count_contacts with the lanes of a block sharing each listed particle's cells, where at
    most lane_rows are listed."""
    b, lane = wp.tid()
    if count[0] > lane_rows:
        return
    d = c.diameter
    h = p.support_radius_m  # (the grid's cell width: Solver.build_grid)
    width = touching.shape[1]
    q = b
    while q < count[0]:
        i = ids[q]
        s_i = slot[i]
        xi = x[i]
        lo, nc, c0, c1 = lane_run(xi, 1.5 * d, h, lane)
        n = int(0)
        k = int(0)
        found = KeptRow()  # (a row holds at most KEPT_ROW: no lane writes more, so no second walk)
        for cc in range(c0, c1):
            for j in wp.hash_grid_query(grid, cell_point(lo, nc, cc, h), 0.0):
                lc = candidate_pair(i, j, xi, s_i, d, skin, x, phase, slot, face_normal, collider_of, coll_rot_rel)
                n += lc[1]
                if lc[0] != 0:
                    if k < KEPT_ROW:
                        found[k] = j
                    k += 1
        first = wp.untile(wp.tile_scan_exclusive(wp.tile(k)))
        total_k = wp.tile_sum(wp.tile(k))[0]
        total_n = wp.tile_sum(wp.tile(n))[0]
        for m in range(wp.min(wp.min(k, KEPT_ROW), width - first)):
            touching[i, first + m] = found[m]
        if lane == 0:
            n_touching[i] = total_k
            if skin == 0.0:
                total_n += wall_contact_count(xi, p.domain_lo, p.domain_hi, d)
            if total_n > 0:
                wp.atomic_add(body_contacts, s_i, total_n)
        q += blocks


@wp.func
def query_order(lo: wp.vec3i, nc: wp.vec3i, xj: wp.vec3, inv: float, j: int) -> int:
    """Where wp.hash_grid_query's walk of the box (lo, nc) meets j at xj: its cell's place in the
    box (x fastest: neighbour_lanes.cell_point), then its index (a cell's points are in index
    order: the grid's sort is stable), as one key (indices below 2^25: Model's capacity)."""
    c = wp.vec3i(int(wp.floor(xj[0] * inv)), int(wp.floor(xj[1] * inv)), int(wp.floor(xj[2] * inv))) - lo
    return (c[0] + nc[0] * (c[1] + nc[1] * c[2])) * 33554432 + j


@wp.kernel
def count_kept(grid: wp.uint64, p: Params, c: ContactParams, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
               slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3], collider_of: wp.array[wp.int32],
               coll_rot_rel: wp.array[wp.quat], interior_nbr: wp.array2d[wp.int32], ids: wp.array[wp.int32],
               count: wp.array[wp.int32], kept_counts: wp.array[wp.int32], kept_rows: wp.array2d[wp.int32],
               body_contacts: wp.array[wp.int32], n_touching: wp.array[wp.int32], touching: wp.array2d[wp.int32]):
    """count_contacts from the kept rows (ContactLists.keep) instead of the grid: each kept
    candidate tested as count_contacts tests it (contact_candidate), the touching ones put in the
    order this substep's query would meet them (query_order), so that the rows, their counts and
    the bodies' contacts are count_contacts' own, entry for entry, and ice_contacts adds the same
    terms in the same order. A particle whose kept row overflowed queries the grid; one that has
    melted since the listing has no contacts (ice_contacts skips it, as list_contacting would)."""
    q = wp.tid()
    if q >= count[0]:
        return
    i = ids[q]
    s_i = slot[i]
    if skips_contacts(i, s_i, phase, interior_nbr):
        n_touching[i] = 0
        return
    d = c.diameter
    n = int(0)
    m_kept = kept_counts[i]
    if m_kept > kept_rows.shape[1]:
        n = query_contacts(i, grid, p, d, 0.0, x, phase, slot, face_normal, collider_of, coll_rot_rel, n_touching,
                           touching)
    else:
        xi = x[i]
        n = wall_contact_count(xi, p.domain_lo, p.domain_hi, d)
        h = p.support_radius_m  # (the grid's cell width: Solver.build_grid)
        lo, nc = query_box_in(xi, 1.5 * d, h)
        inv = 1.0 / h
        keys = KeptRow()
        found = KeptRow()
        k = int(0)
        for m in range(m_kept):
            j = kept_rows[i, m]
            lc = contact_candidate(i, j, xi, s_i, d, x, phase, slot, face_normal, collider_of, coll_rot_rel)
            n += lc[1]
            if lc[0] != 0:
                key = query_order(lo, nc, x[j], inv, j)
                at = k
                while at > 0 and keys[at - 1] > key:  # (insertion: a row is a few entries)
                    keys[at] = keys[at - 1]
                    found[at] = found[at - 1]
                    at -= 1
                keys[at] = key
                found[at] = j
                k += 1
        for m in range(wp.min(k, touching.shape[1])):
            touching[i, m] = found[m]
        n_touching[i] = k
    if n > 0:
        wp.atomic_add(body_contacts, s_i, n)


@wp.kernel
def check_kept(phase: wp.array[wp.int32], x: wp.array[wp.vec3], x_kept: wp.array[wp.vec3], half_skin: float,
               n_changed: wp.array[wp.int32], changed_at: wp.array[wp.int32], stale: wp.array[wp.int32]):
    """The kept rows go stale (stale[0] = 1) where an ice particle has moved more than half the
    skin since they were listed (a pair then may have closed by more than the skin), or a phase
    has changed since (a particle melted, exposing another, or froze: a new candidate)."""
    i = wp.tid()
    if i == 0 and n_changed[0] != changed_at[0]:
        stale[0] = 1
    if phase[i] == ICE and wp.length_sq(x[i] - x_kept[i]) > half_skin * half_skin:
        stale[0] = 1


@wp.kernel
def kept_listed(n_changed: wp.array[wp.int32], changed_at: wp.array[wp.int32], stale: wp.array[wp.int32],
                listings: wp.array[wp.int32]):
    """After a listing: the phase changes it saw, the rows fresh, one listing more."""
    changed_at[0] = n_changed[0]
    stale[0] = 0
    listings[0] = listings[0] + 1


CONTACT_SKIN = 0.25  # [d] how far the kept rows reach past a contact (kept_candidate; within the 1.5 d query)


class ContactLists:
    """count_contacts' outputs for ice_contacts (counts: candidates of each particle; rows: the
    first CONTACT_ROW of them) and its list of the particles that count (ids[:count[0]]).

    keep (stiffness_scaling: body, without colliders): the list, and each listed particle's
    candidates within CONTACT_SKIN d past a contact (kept_candidate), found by one query and kept
    over the substeps while no ice particle moves more than half the skin and no phase changes
    (check_kept; a step begins with them stale: a relabelling changes bodies and the interior).
    Each substep then tests only those (count_kept): the same rows and counts as count_contacts',
    without the query, which was the largest pass of a resting dragon's substep (count_contacts_by_lanes,
    2.7 of 17 ms a step: Fig. 5 on an NVIDIA H200, 2026-12-24)."""

    def __init__(self, capacity: int, device):
        self.counts = wp.zeros(capacity, dtype=wp.int32, device=device)
        # (rows of CONTACT_ROW: a lane keeps that many; a test swaps in rows of none, the overflow path)
        self.rows = wp.zeros((capacity, CONTACT_ROW), dtype=wp.int32, device=device)
        self.ids = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.count = wp.zeros(1, dtype=wp.int32, device=device)
        self.blocks = block_count(capacity, device, CONTACT_BLOCKS_PER_SM)
        self.lane_rows = CONTACT_LANE_ROWS_PER_BLOCK * self.blocks  # (bench_ab.py contact_search sets others)
        self.kept_counts = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.kept_rows = wp.zeros((capacity, KEPT_ROW), dtype=wp.int32, device=device)
        self.x_kept = wp.zeros(capacity, dtype=wp.vec3, device=device)  # positions at the listing [m]
        self.changed_at = wp.zeros(1, dtype=wp.int32, device=device)  # Solver.n_changed at the listing
        self.stale = wp.ones(1, dtype=wp.int32, device=device)  # 1: list again before the next use
        self.listings = wp.zeros(1, dtype=wp.int32, device=device)  # listings made (tests, bench)

    def invalidate(self) -> None:
        """The kept rows list again at their next use (a host call outside any captured graph:
        Simulation.step, before each step's substeps)."""
        self.stale.fill_(1)


def eval_count_contacts(model, state, grid: wp.HashGrid, c: ContactParams, bodies, colliders, interior_nbr: wp.array,
                        lists: ContactLists) -> None:
    """count_contacts over the particles that count (into bodies.contacts and lists' rows)."""
    bodies.contacts.zero_()
    _list_candidates(model, state, grid, c, bodies, colliders, interior_nbr, lists, 0.0,
                     [bodies.contacts, lists.counts, lists.rows])


def _list_candidates(model, state, grid, c, bodies, colliders, interior_nbr, lists, skin: float, out) -> None:
    """list_contacting, then count_contacts (one thread a particle or by lanes) with skin into out."""
    dev = model.device
    lists.count.zero_()
    wp.launch(list_contacting, dim=state.n_sim, device=dev, inputs=[
        grid.id, state.phase, bodies.slot, interior_nbr], outputs=[lists.ids, lists.count])
    common = [grid.id, model.params, c, state.x, state.phase, bodies.slot, model.face_normal, model.collider_of,
              colliders.rot_rel, lists.ids, lists.count, lists.lane_rows, skin]
    wp.launch(count_contacts, dim=state.n_sim, device=dev, inputs=common, outputs=out)
    wp.launch_tiled(count_contacts_by_lanes, dim=[lists.blocks], block_dim=LANES, device=dev,
                    inputs=[*common, lists.blocks], outputs=out)


def keeps_lists(c: ContactParams, keep: bool, colliders) -> bool:
    """Whether count_contacts' candidates are kept over the substeps (ContactLists): with springs
    per body (count_contacts runs), keep asked, and no collider (colliders move and turn)."""
    return bool(c.per_body) and keep and colliders.count == 0


def eval_count_kept(model, state, grid: wp.HashGrid, c: ContactParams, bodies, colliders, interior_nbr: wp.array,
                    lists: ContactLists, n_changed: wp.array) -> None:
    """eval_count_contacts' results from the kept rows (ContactLists), listed again first where
    they are stale (a conditional node in a captured graph: wp.capture_if)."""
    dev = model.device
    n = state.n_sim
    wp.launch(check_kept, dim=n, device=dev, inputs=[
        state.phase, state.x, lists.x_kept, 0.5 * CONTACT_SKIN * c.diameter, n_changed, lists.changed_at,
        lists.stale])

    def relist():
        _list_candidates(model, state, grid, c, bodies, colliders, interior_nbr, lists, CONTACT_SKIN * c.diameter,
                         [bodies.contacts, lists.kept_counts, lists.kept_rows])
        wp.copy(lists.x_kept, state.x, count=n)
        wp.launch(kept_listed, dim=1, device=dev, inputs=[n_changed, lists.changed_at, lists.stale, lists.listings])

    wp.capture_if(lists.stale, on_true=relist)
    bodies.contacts.zero_()
    wp.launch(count_kept, dim=n, device=dev, inputs=[
        grid.id, model.params, c, state.x, state.phase, bodies.slot, model.face_normal, model.collider_of,
        colliders.rot_rel, interior_nbr, lists.ids, lists.count, lists.kept_counts, lists.kept_rows],
        outputs=[bodies.contacts, lists.counts, lists.rows])


def lattice_neighbours(ijk: np.ndarray, object_id: np.ndarray, idx: np.ndarray):
    """occupied(delta): for the particles idx, whether their object holds a particle at lattice
    offset delta (a 3-tuple of voxels) from each, among idx."""
    o = ijk[idx].astype(np.int64) + (1 << 20)
    obj = object_id[idx].astype(np.int64) << 63 - 8

    def key(q):
        return obj ^ ((q[:, 0] << 42) | (q[:, 1] << 21) | q[:, 2])

    sk = np.sort(key(o))

    def occupied(delta) -> np.ndarray:
        qk = key(o + np.asarray(delta, np.int64))
        pos = np.minimum(np.searchsorted(sk, qk), len(sk) - 1)
        return sk[pos] == qk

    return occupied


def rigid_open_faces(ijk: np.ndarray, object_id: np.ndarray, is_rigid: np.ndarray) -> np.ndarray:
    """A bit per voxel face of each rigid particle, set where the face is open (no particle of its
    object beside it): bit 2a + 0 for +e_a, 2a + 1 for -e_a, in the lattice it was voxelised on;
    zero for every other particle. The no-penetration pass holds water off these faces
    (sph.boundary_gap)."""
    out = np.zeros(len(ijk), np.int32)
    idx = np.nonzero(is_rigid)[0]
    if len(idx) == 0:
        return out
    occupied = lattice_neighbours(ijk, object_id, idx)
    bits = np.zeros(len(idx), np.int32)
    for a in range(3):
        for side, sign in ((0, 1), (1, -1)):
            delta = [0, 0, 0]
            delta[a] = sign
            bits[~occupied(delta)] |= 1 << (2 * a + side)
    out[idx] = bits
    return out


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
    occupied = lattice_neighbours(ijk, object_id, idx)
    acc = np.zeros((len(idx), 3))
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                if dx == dy == dz == 0:
                    continue
                acc[occupied((dx, dy, dz))] -= [dx, dy, dz]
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


def eval_interior(model, state, grid: wp.HashGrid, slot: wp.array, interior_nbr: wp.array) -> None:
    """find_interior over the state (grid built on its positions); interior_nbr: (capacity, 6) int32."""
    wp.launch(find_interior, dim=state.n, device=model.device, inputs=[
        grid.id, model.params, state.x, state.phase, slot], outputs=[interior_nbr])


def eval_ice_contacts(model, state, grid: wp.HashGrid, c: ContactParams, dt: float, bodies,
                      spring: wp.array, f_contact: wp.array, colliders, interior_nbr: wp.array,
                      lists: ContactLists, listed: bool = True, keep: bool = False,
                      n_changed: wp.array | None = None) -> None:
    """DEM contacts of the ice particles of every body (with each other, rigid objects, colliders
    and the domain walls): forces into f_contact, reactions onto the colliders' sums. bodies:
    rigid_bodies.RigidBodies (slot of each particle; particles and contacts of each body);
    interior_nbr: find_interior's (all -1 in column 0: no particle skipped). lists: into which
    count_contacts lists what each particle touches (stiffness_scaling: body, which runs
    count_contacts; otherwise unused, any size); listed: ice_contacts then walks those lists
    (False: it queries the grid, as it does without body scaling); keep: count_contacts' rows from
    the rows lists keeps over substeps (ContactLists; without colliders), with n_changed the phase
    changes so far (Solver.n_changed: a change lists again)."""
    if keeps_lists(c, keep, colliders):
        eval_count_kept(model, state, grid, c, bodies, colliders, interior_nbr, lists, n_changed)
    elif c.per_body:
        eval_count_contacts(model, state, grid, c, bodies, colliders, interior_nbr, lists)
    kernel = ice_contacts_listed if listed and c.per_body else ice_contacts
    wp.launch(kernel, dim=state.n_sim, device=model.device, inputs=[
        grid.id, model.params, c, dt, state.x, state.v, state.phase, bodies.slot, model.face_normal,
        model.collider_of, colliders.pos, colliders.rot_rel, colliders.mu, colliders.eta, bodies.n_particles,
        bodies.contacts, bodies.pinned, interior_nbr, lists.counts, lists.rows, spring, f_contact,
        colliders.force, colliders.torque, colliders.contacts])
