"""Ice bodies as rigid bodies (paper Sec. 5 and Sec. 6).

Each connected component of ice is a body. Per body, by parallel reduction over its particles:
mass M, centre of mass, inertia, force F = sum_i (f_fluid_i + f_rigid_i) + M g and torque
T = sum_i (x_i - x_cm) x (f_fluid_i + f_rigid_i). Then (Sec. 5) v += F/M dt, L += T dt,
omega = I^-1 L with I = R I_body R^T in the world frame from the current orientation R, and the
orientation advances by the rotation omega dt. Particles follow rigidly: x_i = x_cm + R r_i with
r_i their fixed offsets in the body frame (no drift of the shape, whatever the number of steps).

Identity (done on the device but for a table of (component, previous body, count) triples): a
body keeps its id while it shrinks; when it splits, the part holding most of its particles keeps
the id and each other part gets a new one; when bodies freeze together, the merged body keeps the
id of the one that gave it most particles; ids are never reused. A pinned body stays where it is;
of a pinned body that splits only the part keeping the id stays pinned; a body that freezes onto a
pinned one is pinned with it.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .frame import BodyState
from .neighbour_lanes import block_count, tiled_blocks
from .params import ICE, RIGID

wp.set_module_options({"enable_backward": False})


# --- relabelling ---------------------------------------------------------------------------------
@wp.kernel
def root_flags(label: wp.array[wp.int32], flag: wp.array[wp.int32]):
    i = wp.tid()
    flag[i] = wp.where(label[i] == i, 1, 0)


@wp.kernel
def pair_keys(label: wp.array[wp.int32], rank: wp.array[wp.int32], flag: wp.array[wp.int32],
              old_slot: wp.array[wp.int32], n_old: int, sentinel: int,
              comp: wp.array[wp.int32], keys: wp.array[wp.int32], vals: wp.array[wp.int32]):
    i = wp.tid()
    lab = label[i]
    if lab < 0:
        comp[i] = -1
        keys[i] = sentinel
    else:
        c = rank[lab] - flag[lab]  # inclusive scan -> exclusive rank of the root
        comp[i] = c
        keys[i] = c * (n_old + 1) + (old_slot[i] + 1)
    vals[i] = i


@wp.kernel
def assign_bodies(comp: wp.array[wp.int32], new_id: wp.array[wp.int32], slot: wp.array[wp.int32],
                  body_id: wp.array[wp.int32]):
    i = wp.tid()
    c = comp[i]
    slot[i] = c
    body_id[i] = wp.where(c >= 0, new_id[wp.max(c, 0)], -1)


@wp.kernel
def inherit_orientation(inherit: wp.array[wp.int32], q_old: wp.array[wp.quat], q_new: wp.array[wp.quat]):
    b = wp.tid()
    s = inherit[b]
    q_new[b] = wp.where(s >= 0, q_old[wp.max(s, 0)], wp.quat_identity())


# The relabelling in place (RigidBodies.relabel_in_place): where the components are the bodies
# there were, less what melted and plus ice that froze onto them, and in the same order, every
# table the full relabelling would build is the one there is, and only the particles' slots and
# the bodies' sums need doing, all on the device. These kernels decide that (held[0] = 1: yes)
# from each component's old slots and each old slot's components (their least and largest).
UNSET = wp.constant(2147483647)
RELABEL_SKIPPED = 2.0  # RigidBodies.held where a step's captured relabelling found no phase changed


@wp.kernel
def gather_slots(label: wp.array[wp.int32], slot: wp.array[wp.int32], slot_lo: wp.array[wp.int32],
                 slot_hi: wp.array[wp.int32], comp_lo: wp.array[wp.int32], comp_hi: wp.array[wp.int32]):
    """For each ice particle that was in a body: its component's old slots, its old slot's components."""
    i = wp.tid()
    c = label[i]
    s = slot[i]
    if c >= 0 and s >= 0:
        wp.atomic_min(slot_lo, c, s)
        wp.atomic_max(slot_hi, c, s)
        wp.atomic_min(comp_lo, s, c)
        wp.atomic_max(comp_hi, s, c)


@wp.kernel
def check_roots(label: wp.array[wp.int32], slot_lo: wp.array[wp.int32], slot_hi: wp.array[wp.int32],
                comp_lo: wp.array[wp.int32], comp_hi: wp.array[wp.int32], held: wp.array[wp.float64]):
    """At each component's root: one old slot, holding no other component; else not held."""
    r = wp.tid()
    if label[r] != r:
        return
    lo = slot_lo[r]
    if lo == UNSET or lo != slot_hi[r]:
        held[0] = wp.float64(0.0)  # (ice of no body, new; or two bodies joined)
        return
    if comp_lo[lo] != r or comp_hi[lo] != r:
        held[0] = wp.float64(0.0)  # (a body split)


@wp.kernel
def check_slots(comp_lo: wp.array[wp.int32], comp_hi: wp.array[wp.int32], k: int, held: wp.array[wp.float64]):
    """Every old slot still has a component (no body melted away), and the slots' components come
    in the slots' order: the full relabelling gives the j-th root (by index) slot j. With
    check_roots' one slot a component and one component a slot, that is a root's rank among the
    roots being its slot, checked over the k slots (no scan over the particles: none in a captured
    conditional node, where a scan's temporary allocation is not allowed)."""
    s = wp.tid()
    if comp_hi[s] < 0:
        held[0] = wp.float64(0.0)
        return
    if s + 1 < k and comp_lo[s] >= comp_lo[s + 1]:
        held[0] = wp.float64(0.0)  # (the components' order changed)


@wp.kernel
def assign_in_place(held: wp.array[wp.float64], label: wp.array[wp.int32], slot_lo: wp.array[wp.int32],
                    ids: wp.array[wp.int32], slot: wp.array[wp.int32], body_id: wp.array[wp.int32]):
    """assign_bodies' result where held (each component keeps its body's slot and id); else nothing."""
    if held[0] == wp.float64(0.0):
        return
    i = wp.tid()
    c = label[i]
    if c >= 0:
        s = slot_lo[c]
        slot[i] = s
        body_id[i] = ids[s]
    else:
        slot[i] = -1
        body_id[i] = -1


# The relabelling's sums per body (mass, momentum, inertia, angular momentum) are taken a block of
# BODY_BLOCK particles at a time: a block whose particles (those in a body) are all in one body adds
# its tile sum once, a block that straddles bodies adds particle by particle. One atomic add per
# particle into the same doubles held one relabelling of Fig. 8's 133k-particle bunny at 3.0 ms on
# an H100 (body_frame 1.9, reduce_mass 1.1). On the CPU a block is one particle: the same sums in
# the same order as one add per particle.
BODY_BLOCK = 256
NO_BODY = wp.constant(2147483647)
vec8d = wp.types.vector(length=8, dtype=wp.float64)
vec12d = wp.types.vector(length=12, dtype=wp.float64)


@wp.func
def block_body(s: int) -> int:
    """The one body slot of every particle in this block that has one, or -1 (none has one, or
    they are in different bodies)."""
    lo = wp.tile_min(wp.tile(wp.where(s >= 0, s, NO_BODY)))[0]
    hi = wp.tile_max(wp.tile(s))[0]
    if lo == hi:
        return hi
    return -1


@wp.func
def slot_of(slot: wp.array[wp.int32], i: int, n: int) -> int:
    """Particle i's body slot, -1 past the end of a tiled launch's last block."""
    if i < n:
        return slot[i]
    return -1


@wp.kernel
def reduce_mass(slot: wp.array[wp.int32], mass: wp.array[float], x: wp.array[wp.vec3], v: wp.array[wp.vec3],
                n: int, m_b: wp.array[wp.float64], mx_b: wp.array[wp.vec3d], mv_b: wp.array[wp.vec3d],
                count_b: wp.array[wp.int32]):
    """Each body's mass, first moment and momentum (SI, float64) and particle count."""
    b, lane = wp.tid()
    i = b * wp.block_dim() + lane
    s = slot_of(slot, i, n)
    c = vec8d(wp.float64(0.0))  # (m, m x, m v, 1)
    if s >= 0:
        m = wp.float64(mass[i])
        mx = m * wp.vec3d(x[i])
        mv = m * wp.vec3d(v[i])
        c = vec8d(m, mx[0], mx[1], mx[2], mv[0], mv[1], mv[2], wp.float64(1.0))
    one = block_body(s)
    if one >= 0:
        c = wp.tile_sum(wp.tile(c, preserve_type=True))[0]
        s = wp.where(lane == 0, one, -1)
    if s >= 0:
        wp.atomic_add(m_b, s, c[0])
        wp.atomic_add(mx_b, s, wp.vec3d(c[1], c[2], c[3]))
        wp.atomic_add(mv_b, s, wp.vec3d(c[4], c[5], c[6]))
        wp.atomic_add(count_b, s, int(c[7]))


@wp.kernel
def finish_mass(m_b: wp.array[wp.float64], mx_b: wp.array[wp.vec3d], mv_b: wp.array[wp.vec3d],
                com: wp.array[wp.vec3], vel: wp.array[wp.vec3]):
    b = wp.tid()
    inv = wp.float64(1.0) / m_b[b]
    com[b] = wp.vec3(mx_b[b] * inv)
    vel[b] = wp.vec3(mv_b[b] * inv)


@wp.kernel
def body_frame(slot: wp.array[wp.int32], mass: wp.array[float], x: wp.array[wp.vec3], v: wp.array[wp.vec3],
               n: int, com: wp.array[wp.vec3], q: wp.array[wp.quat], self_inertia: float,
               r_body: wp.array[wp.vec3], inertia_b: wp.array[wp.mat33d], ang_b: wp.array[wp.vec3d]):
    """Offsets in the body frame, body-frame inertia and world angular momentum about the centre."""
    b, lane = wp.tid()
    i = b * wp.block_dim() + lane
    s = slot_of(slot, i, n)
    c = vec12d(wp.float64(0.0))  # (the inertia's 9 entries, m r x v)
    if s >= 0:
        m = mass[i]
        rw = x[i] - com[s]
        rb = wp.quat_rotate_inv(q[s], rw)
        r_body[i] = rb
        # a voxel's own inertia m d^2 / 6 keeps one-particle bodies invertible
        ii = wp.mat33d(m * (wp.dot(rb, rb) * wp.identity(3, float) - wp.outer(rb, rb))
                       + (m * self_inertia) * wp.identity(3, float))
        L = wp.vec3d(m * wp.cross(rw, v[i]))
        c = vec12d(ii[0, 0], ii[0, 1], ii[0, 2], ii[1, 0], ii[1, 1], ii[1, 2], ii[2, 0], ii[2, 1], ii[2, 2],
                   L[0], L[1], L[2])
    one = block_body(s)
    if one >= 0:
        c = wp.tile_sum(wp.tile(c, preserve_type=True))[0]
        s = wp.where(lane == 0, one, -1)
    if s >= 0:
        wp.atomic_add(inertia_b, s, wp.mat33d(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8]))
        wp.atomic_add(ang_b, s, wp.vec3d(c[9], c[10], c[11]))


@wp.kernel
def finish_frame(inertia_b: wp.array[wp.mat33d], ang_b: wp.array[wp.vec3d], m_b: wp.array[wp.float64],
                 self_inertia: float, q: wp.array[wp.quat], vel: wp.array[wp.vec3], pinned: wp.array[wp.int32],
                 inertia_inv: wp.array[wp.mat33], ang: wp.array[wp.vec3]):
    """The particles' orbital angular momentum gives the spin omega = I_orbital^-1 sum m r x v;
    the body's L = I omega then includes each voxel's own inertia, so a body keeps spinning as its
    particles did (a one-particle body has no orbital inertia and starts without spin)."""
    b = wp.tid()
    ib = inertia_b[b]
    inertia_inv[b] = wp.inverse(wp.mat33(ib))
    if pinned[b] != 0:
        vel[b] = wp.vec3(0.0)
        ang[b] = wp.vec3(0.0)
        return
    own = m_b[b] * wp.float64(self_inertia)
    i_orb = ib - own * wp.identity(3, wp.float64)
    R = wp.quat_to_matrix(q[b])
    i_orb_w = wp.mat33(R) * wp.mat33(i_orb) * wp.transpose(wp.mat33(R))
    i_w = wp.mat33(R) * wp.mat33(ib) * wp.transpose(wp.mat33(R))
    tr = i_orb_w[0, 0] + i_orb_w[1, 1] + i_orb_w[2, 2]
    if wp.abs(wp.determinant(i_orb_w)) > 1.0e-9 * tr * tr * tr:
        w = wp.inverse(i_orb_w) * wp.vec3(ang_b[b])
        ang[b] = i_w * w
    else:
        ang[b] = wp.vec3(0.0)


# --- motion ----------------------------------------------------------------------------------------
# Each body's force and torque are summed into FORCE_LANES partial sums (particle i into lane
# i mod FORCE_LANES), which integrate_bodies adds up: a body of 236k particles otherwise has every
# thread of the step atomically adding into the same six doubles, and that contention was the
# largest phase of the paper's Fig. 5 scene on an H100 (issue 12).
FORCE_LANES = wp.constant(64)


@wp.func
def relaxed_water_force(i: int, f_water: wp.vec3, relax: float, f_kept: wp.array[wp.vec3]) -> wp.vec3:
    """solver.coupling_relaxation: the water's force on body particle i moved by relax of the way
    from what the body felt last substep toward what the water gives now (a first-order filter
    over substeps; relax 1: the force as given, f_kept untouched)."""
    if relax >= 1.0:
        return f_water
    f = f_kept[i] + relax * (f_water - f_kept[i])
    f_kept[i] = f
    return f


@wp.kernel
def accumulate_forces(slot: wp.array[wp.int32], phase: wp.array[wp.int32], pinned: wp.array[wp.int32],
                      x: wp.array[wp.vec3], f_fluid: wp.array[wp.vec3], f_contact: wp.array[wp.vec3],
                      com: wp.array[wp.vec3], skip_zero: int, relax: float, f_kept: wp.array[wp.vec3],
                      force: wp.array[wp.vec3d], torque: wp.array[wp.vec3d]):
    """Each body particle's water and contact force, and its torque about the centre of mass, into
    the body's lanes. skip_zero = 1: a particle whose force is exactly zero (inside its body, away
    from water and contacts: most of a large body) adds nothing, which changes no sum (x + 0 = x
    exactly, also for the -0 components of r x 0) and saves most of the atomics in a large body.
    relax < 1 (solver.coupling_relaxation): the water's part relaxed (relaxed_water_force); a
    particle in no free body keeps nothing, so one that joins a body starts from zero."""
    i = wp.tid()
    s = slot[i]
    if s < 0 or phase[i] != ICE or pinned[s] != 0:
        # a particle that melted during this step has left its body already; a pinned body does
        # not move (integrate_bodies ignores its force)
        if relax < 1.0 and phase[i] != RIGID:
            if f_kept[i][0] != 0.0 or f_kept[i][1] != 0.0 or f_kept[i][2] != 0.0:
                f_kept[i] = wp.vec3(0.0)
        return
    f = relaxed_water_force(i, f_fluid[i], relax, f_kept) + f_contact[i]
    if skip_zero != 0 and f[0] == 0.0 and f[1] == 0.0 and f[2] == 0.0:
        return
    lane = s * FORCE_LANES + i % FORCE_LANES
    wp.atomic_add(force, lane, wp.vec3d(f))
    wp.atomic_add(torque, lane, wp.vec3d(wp.cross(x[i] - com[s], f)))


@wp.kernel
def integrate_bodies(dt: float, gravity: wp.vec3, count: wp.array[wp.int32], m_b: wp.array[wp.float64],
                     inertia_inv: wp.array[wp.mat33], pinned: wp.array[wp.int32], force: wp.array[wp.vec3d],
                     torque: wp.array[wp.vec3d], com: wp.array[wp.vec3], vel: wp.array[wp.vec3], ang: wp.array[wp.vec3],
                     q: wp.array[wp.quat], omega: wp.array[wp.vec3]):
    b = wp.tid()
    if b >= count[0]:  # (launched over the slots' capacity: the body count is read here, see RigidBodies.count_d)
        return
    fd = wp.vec3d(0.0)
    td = wp.vec3d(0.0)
    for k in range(FORCE_LANES):
        fd += force[b * FORCE_LANES + k]
        td += torque[b * FORCE_LANES + k]
        force[b * FORCE_LANES + k] = wp.vec3d(0.0)
        torque[b * FORCE_LANES + k] = wp.vec3d(0.0)
    f = wp.vec3(fd)
    t = wp.vec3(td)
    if pinned[b] != 0:
        vel[b] = wp.vec3(0.0)
        ang[b] = wp.vec3(0.0)
        omega[b] = wp.vec3(0.0)
        return
    v = vel[b] + dt * (f / float(m_b[b]) + gravity)
    L = ang[b] + dt * t
    qb = q[b]
    R = wp.quat_to_matrix(qb)
    w = R * inertia_inv[b] * wp.transpose(R) * L  # omega = I^-1 L, I in the world frame
    angle = wp.length(w) * dt
    if angle > 1.0e-12:
        qb = wp.normalize(wp.quat_from_axis_angle(wp.normalize(w), angle) * qb)
    # the spin the particles get: omega at the new orientation, so that their sum m r x v (plus the
    # voxels' own spin) is exactly L
    R = wp.quat_to_matrix(qb)
    vel[b] = v
    ang[b] = L
    omega[b] = R * inertia_inv[b] * wp.transpose(R) * L
    q[b] = qb
    com[b] = com[b] + dt * v


@wp.kernel
def follow_bodies(slot: wp.array[wp.int32], phase: wp.array[wp.int32], r_body: wp.array[wp.vec3],
                  com: wp.array[wp.vec3], q: wp.array[wp.quat], vel: wp.array[wp.vec3], omega: wp.array[wp.vec3],
                  x: wp.array[wp.vec3], v: wp.array[wp.vec3]):
    i = wp.tid()
    s = slot[i]
    if s < 0 or phase[i] != ICE:
        return
    r = wp.quat_rotate(q[s], r_body[i])
    x[i] = com[s] + r
    v[i] = vel[s] + wp.cross(omega[s], r)


class RigidBodies:
    """Per-body state on the device (slots 0..count-1) and the relabelling that maps components to
    stable ids. Only tables of size ~count cross to the host, and only when a phase changed."""

    def __init__(self, model):
        self.model = model
        self.device = model.device
        cap = model.capacity
        dev = self.device
        self.slot = wp.full(cap, -1, dtype=wp.int32, device=dev)  # body slot of each particle
        self.r_body = wp.zeros(cap, dtype=wp.vec3, device=dev)
        self.f_contact = wp.zeros(cap, dtype=wp.vec3, device=dev)
        # solver.coupling_relaxation: the water's force each body particle felt last substep
        # (accumulate_forces); allocated only where the option is on
        self.relax = float(model.scene.solver.coupling_relaxation)
        self.f_kept = wp.zeros(cap if self.relax < 1.0 else 1, dtype=wp.vec3, device=dev)
        self._flag = wp.zeros(cap, dtype=wp.int32, device=dev)
        self._rank = wp.zeros(cap, dtype=wp.int32, device=dev)
        self._comp = wp.zeros(cap, dtype=wp.int32, device=dev)
        self._keys = wp.zeros(2 * cap, dtype=wp.int32, device=dev)
        self._vals = wp.zeros(2 * cap, dtype=wp.int32, device=dev)
        self._run_vals = wp.zeros(cap, dtype=wp.int32, device=dev)
        self._run_lens = wp.zeros(cap, dtype=wp.int32, device=dev)
        self._slot_lo = wp.zeros(cap, dtype=wp.int32, device=dev)  # (relabel_in_place: each component's old slots)
        self._slot_hi = wp.zeros(cap, dtype=wp.int32, device=dev)
        # 1: the last relabel_in_place held, 0: it did not, RELABEL_SKIPPED: none ran (Simulation._relabel)
        self.held = wp.zeros(1, dtype=wp.float64, device=dev)
        self.ids_d = wp.zeros(1, dtype=wp.int32, device=dev)  # the slots' ids on the device (the last full relabelling's)
        # wetted_contacts: the free bodies' surface particles and those near water, listed this
        # substep (counts: their lengths), the blocks of lanes that walk them, and what contact_heads
        # found each near-water one resting on (direction sum, gap, nearest solid), read again by contact_films
        self.surface_ids = wp.zeros(cap, dtype=wp.int32, device=dev)
        self.wet_ids = wp.zeros(cap, dtype=wp.int32, device=dev)
        self.surface_counts = wp.zeros(2, dtype=wp.int32, device=dev)
        self.surface_blocks = block_count(cap, dev)
        self.rest_normal = wp.zeros(cap, dtype=wp.vec3, device=dev)
        self.rest_gap = wp.zeros(cap, dtype=float, device=dev)
        self.rest_nearest = wp.zeros(cap, dtype=wp.int32, device=dev)
        # each surface particle's last wide query: no foreign solid within CLEAR_REACH (rest_clear 1),
        # found while the contacts' kept rows had been listed rest_listing times (wetted_contacts)
        self.rest_clear = wp.zeros(cap, dtype=wp.int32, device=dev)
        self.rest_listing = wp.full(cap, -1, dtype=wp.int32, device=dev)
        self.count = 0
        # the body count on the device, which integrate_bodies reads: a captured substep loop is
        # launched over the slots' capacity, so a relabelling that only changes the count (a drop
        # freezing apart, a block split in two) leaves the graph valid (simulation._graph_signature)
        self.count_d = wp.zeros(1, dtype=wp.int32, device=self.device)
        self.ids = np.zeros(0, np.int32)  # id of each slot
        self.pinned_host = np.zeros(0, bool)
        self.next_id = 0
        self._alloc(16)
        self.last_relabel_pairs = 0
        self.skip_zero_forces = True  # accumulate_forces skips exact zeros (False: every particle adds; tests)

    def _alloc(self, cap_b: int) -> None:
        dev = self.device
        self.cap_b = cap_b
        self.m = wp.zeros(cap_b, dtype=wp.float64, device=dev)
        self.com = wp.zeros(cap_b, dtype=wp.vec3, device=dev)
        self.vel = wp.zeros(cap_b, dtype=wp.vec3, device=dev)
        self.ang = wp.zeros(cap_b, dtype=wp.vec3, device=dev)  # angular momentum L (world)
        self.omega = wp.zeros(cap_b, dtype=wp.vec3, device=dev)
        self.q = wp.array([wp.quat_identity()] * cap_b, dtype=wp.quat, device=dev)
        self.inertia_inv = wp.zeros(cap_b, dtype=wp.mat33, device=dev)
        self.pinned = wp.zeros(cap_b, dtype=wp.int32, device=dev)
        self.n_particles = wp.zeros(cap_b, dtype=wp.int32, device=dev)
        self.contacts = wp.zeros(cap_b, dtype=wp.int32, device=dev)  # this substep's (contact.count_contacts)
        self.force = wp.zeros(cap_b * FORCE_LANES, dtype=wp.vec3d, device=dev)  # partial sums (FORCE_LANES)
        self.torque = wp.zeros(cap_b * FORCE_LANES, dtype=wp.vec3d, device=dev)
        self._mx = wp.zeros(cap_b, dtype=wp.vec3d, device=dev)
        self._mv = wp.zeros(cap_b, dtype=wp.vec3d, device=dev)
        self._inertia = wp.zeros(cap_b, dtype=wp.mat33d, device=dev)
        self._angd = wp.zeros(cap_b, dtype=wp.vec3d, device=dev)
        # the water's head at the edges of each body's wetted contacts: sum of w phi, sum of w (wetted_contacts.py)
        self.contact_head_sum = wp.zeros(cap_b, dtype=wp.float64, device=dev)
        self.contact_head_weight = wp.zeros(cap_b, dtype=wp.float64, device=dev)
        self._comp_lo = wp.zeros(cap_b, dtype=wp.int32, device=dev)  # (relabel_in_place: each old slot's components)
        self._comp_hi = wp.zeros(cap_b, dtype=wp.int32, device=dev)

    # ------------------------------------------------------------------------------------------
    def relabel(self, state, labels: wp.array, first: bool) -> None:
        """Turn component labels (max particle index per component, -1 off ice) into bodies."""
        dev = self.device
        n = state.n
        wp.launch(root_flags, dim=n, inputs=[labels, self._flag], device=dev)
        wp.utils.array_scan(self._flag[:n], self._rank[:n], inclusive=True)
        k = int(self._rank[n - 1: n].numpy()[0]) if n else 0
        n_old = self.count
        sentinel = k * (n_old + 1) + n_old + 1
        wp.launch(pair_keys, dim=n, device=dev, inputs=[labels, self._rank, self._flag, self.slot, n_old,
                                                      sentinel, self._comp, self._keys, self._vals])
        wp.utils.radix_sort_pairs(self._keys, self._vals, n)
        runs = wp.utils.runlength_encode(self._keys, self._run_vals, self._run_lens, value_count=n)
        keys = self._run_vals[:runs].numpy()
        lens = self._run_lens[:runs].numpy()
        keep = keys != sentinel
        keys, lens = keys[keep], lens[keep]
        self.last_relabel_pairs = len(keys)
        comp = keys // (n_old + 1)
        old = keys % (n_old + 1) - 1
        new_id, inherit, pinned = self._decide(k, comp, old, lens, first, state)
        if k > self.cap_b:
            q_old = self.q
            self._alloc(max(k, 2 * self.cap_b))
        else:
            q_old = wp.clone(self.q)
        self.count = k
        self.count_d.fill_(k)
        self.ids = new_id
        self.pinned_host = pinned
        if k == 0:
            wp.launch(assign_bodies, dim=n, device=dev, inputs=[self._comp, wp.zeros(1, dtype=wp.int32, device=dev),
                                                               self.slot, state.body_id])
            return
        self.ids_d = wp.array(new_id, dtype=wp.int32, device=dev)
        wp.launch(assign_bodies, dim=n, device=dev, inputs=[self._comp, self.ids_d, self.slot, state.body_id])
        wp.launch(inherit_orientation, dim=k, device=dev,
                  inputs=[wp.array(inherit, dtype=wp.int32, device=dev), q_old, self.q])
        wp.copy(self.pinned, wp.array(pinned.astype(np.int32), dtype=wp.int32, device=dev), count=k)
        self._body_frames(state)

    def relabel_in_place(self, state, labels: wp.array) -> None:
        """The relabelling where the components are the bodies there were (less what melted, plus
        ice frozen onto one of them, none joined, split or gone) and in the order they were: then
        relabel() would keep every body's slot, id, orientation and pin, so only the particles'
        slots and ids and the bodies' sums are done, on the device, with no host read and no
        sort. Whether that held is decided on the device too (held[0]: 1 it held, 0 it did not,
        and nothing was changed but the bodies' sums, which relabel() then does again). The
        caller reads held with the step's statistics and calls relabel() where it did not: the
        same result either way (test_relabel_in_place.py compares them bit for bit). With no body
        yet, held is 0 at once."""
        dev = self.device
        n = state.n
        k = self.count
        self.held.fill_(1.0 if k > 0 else 0.0)
        if k == 0 or n == 0:
            return
        self._slot_lo.fill_(int(UNSET))
        self._slot_hi.fill_(-1)
        self._comp_lo.fill_(int(UNSET))
        self._comp_hi.fill_(-1)
        wp.launch(gather_slots, dim=n, device=dev, inputs=[labels, self.slot, self._slot_lo, self._slot_hi,
                                                           self._comp_lo, self._comp_hi])
        wp.launch(check_roots, dim=n, device=dev, inputs=[labels, self._slot_lo, self._slot_hi, self._comp_lo,
                                                          self._comp_hi, self.held])
        wp.launch(check_slots, dim=k, device=dev, inputs=[self._comp_lo, self._comp_hi, k, self.held])
        wp.launch(assign_in_place, dim=n, device=dev, inputs=[self.held, labels, self._slot_lo, self.ids_d, self.slot,
                                                              state.body_id])
        self._body_frames(state)

    def _body_frames(self, state) -> None:
        """Each body's mass, centre, velocity, inertia and angular momentum from its particles now,
        and the particles' offsets in its frame (after the slots are assigned)."""
        dev = self.device
        n = state.n
        k = self.count
        m = self.model
        for a in (self.m, self._mx, self._mv, self.n_particles, self._inertia, self._angd):
            a.zero_()
        blocks = [tiled_blocks(n, BODY_BLOCK, dev)]
        wp.launch_tiled(reduce_mass, dim=blocks, device=dev, block_dim=BODY_BLOCK,
                        inputs=[self.slot, m.mass, state.x, state.v, n, self.m, self._mx, self._mv, self.n_particles])
        wp.launch(finish_mass, dim=k, device=dev, inputs=[self.m, self._mx, self._mv, self.com, self.vel])
        d = m.scene.voxel_size_m
        wp.launch_tiled(body_frame, dim=blocks, device=dev, block_dim=BODY_BLOCK,
                        inputs=[self.slot, m.mass, state.x, state.v, n, self.com, self.q, d * d / 6.0, self.r_body,
                                self._inertia, self._angd])
        wp.launch(finish_frame, dim=k, device=dev, inputs=[self._inertia, self._angd, self.m, d * d / 6.0, self.q,
                                                         self.vel, self.pinned, self.inertia_inv, self.ang])
        self.omega.zero_()

    def _decide(self, k, comp, old, lens, first, state):
        """Ids, orientation source and pinned flag of each new component (host, O(#pairs))."""
        new_id = np.full(k, -1, np.int32)
        inherit = np.full(k, -1, np.int32)
        pinned = np.zeros(k, bool)
        if first:
            # the scene's objects: pinned where the object says so
            pin = self.model.pinned.numpy()[: state.n] if k else None
            slot_of = self._comp.numpy()[: state.n]
            for c in range(k):
                new_id[c] = self.next_id
                self.next_id += 1
            if k:
                np.logical_or.at(pinned, slot_of[slot_of >= 0], pin[slot_of >= 0] != 0)
            return new_id, inherit, pinned
        # main previous body of each component: the one that gave it most particles (ties: older id)
        best = {}
        for c, s, n in zip(comp.tolist(), old.tolist(), lens.tolist()):
            if s < 0:
                continue
            cur = best.get(c)
            if cur is None or n > cur[1] or (n == cur[1] and self.ids[s] < self.ids[cur[0]]):
                best[c] = (s, n)
        # each previous body's id goes to the component holding most of its particles
        winner = {}
        for c, s, n in zip(comp.tolist(), old.tolist(), lens.tolist()):
            if s < 0:
                continue
            w = winner.get(s)
            if w is None or n > w[1]:
                winner[s] = (c, n)
        for c in range(k):
            b = best.get(c)
            if b is not None and winner[b[0]][0] == c:
                new_id[c] = self.ids[b[0]]
                inherit[c] = b[0]
            else:
                new_id[c] = self.next_id
                self.next_id += 1
                if b is not None:
                    inherit[c] = b[0]  # a fragment keeps its parent's orientation
        # pinned: a previous pinned body pins the component that took most of it (so a free body
        # frozen onto a pinned one is pinned too; a fragment breaking off is free)
        for s, (c, _) in winner.items():
            if self.pinned_host[s]:
                pinned[c] = True
        return new_id, inherit, pinned

    # ------------------------------------------------------------------------------------------
    def step(self, state, dt: float, gravity) -> None:
        if self.count == 0:
            return
        dev = self.device
        n = state.n_sim
        wp.launch(accumulate_forces, dim=n, device=dev, inputs=[
            self.slot, state.phase, self.pinned, state.x, state.f_fluid, self.f_contact, self.com,
            int(self.skip_zero_forces), self.relax, self.f_kept, self.force, self.torque])
        wp.launch(integrate_bodies, dim=self.cap_b, device=dev, inputs=[
            dt, gravity, self.count_d, self.m, self.inertia_inv, self.pinned, self.force, self.torque, self.com, self.vel,
            self.ang, self.q, self.omega])
        wp.launch(follow_bodies, dim=n, device=dev, inputs=[
            self.slot, state.phase, self.r_body, self.com, self.q, self.vel, self.omega], outputs=[state.x, state.v])

    def bodies(self) -> list[BodyState]:
        """Per body (small copies): id, mass, centre of mass, orientation, velocities, counts."""
        k = self.count
        if k == 0:
            return []
        m = self.m.numpy()[:k]
        com = self.com.numpy()[:k]
        q = self.q.numpy()[:k]
        v = self.vel.numpy()[:k]
        L = self.ang.numpy()[:k]
        w = self.omega.numpy()[:k]
        cnt = self.n_particles.numpy()[:k]
        return [BodyState(id=int(self.ids[b]), mass_kg=float(m[b]), center_of_mass_m=com[b].astype(float),
                          orientation_xyzw=q[b].astype(float), linear_velocity_m_s=v[b].astype(float),
                          angular_velocity_rad_s=w[b].astype(float), angular_momentum_kg_m2_s=L[b].astype(float),
                          particle_count=int(cnt[b]), pinned=bool(self.pinned_host[b])) for b in range(k)]
