"""Iso-surfaces of ice and water for viewing (paper Sec. 7: "iso-surfaces of a density field,
extracted by marching cubes").

Each phase gets a smoothed indicator on a regular grid,

    phi(x) = (1 / c) * sum_j w(|x - x_j|, h),    w(r, h) = (1 - r^2/h^2)^3 for r < h,

over that phase's particles j, with c the same sum over an infinite voxel lattice at a lattice
point (so phi = 1 inside a full block of particles, 0 far outside: the level 0.5 lies halfway
between the outer particle centres and empty space, i.e. on the voxel faces of a flat side). The
grid is the bounding box of the particles asked for, grown by h and one cell, at
``cell_size_voxels * d`` (coarsened to ``max_cells``). Warp's marching cubes
(``wp.geometry.IsoSurfaceMarchingCubes``, the class behind the older ``wp.MarchingCubes``) cuts the
field at ``iso_level``; vertex normals are -grad(phi)/|grad(phi)|, evaluated from the particles at
each vertex (exact for the field, not a finite difference of the grid).

A particle too far from others of its phase for the field to reach the level at its own centre
(a drop in flight, a bead of a one-particle film: one particle alone peaks at 1/c ~ 0.19) would
vanish from the surface; each such particle is drawn as a small sphere of its own volume d^3
(a polyhedron of 32 faces), part of its phase's mesh (``Mesh.n_drops`` of them), so drops show.

Every phase is built from one neighbour pass over the grid; everything stays on the device until
``Surfaces.numpy()`` (one copy per array). Nothing here feeds back into the simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import warp as wp
import warp.geometry  # noqa: F401 - (a submodule: wp.geometry is not loaded by `import warp`)

from .params import ICE, RIGID, WATER

wp.set_module_options({"enable_backward": False})

PHASE_NAMES = {0: "ice", 1: "water", 2: "rigid"}
assert (ICE, WATER, RIGID) == (0, 1, 2)  # (the field index is the phase)


@wp.func
def smooth_w(r2: float, h2: float) -> float:
    """(1 - r^2/h^2)^3 inside the support, 0 outside: smooth (C2) and cheap, no square root."""
    if r2 >= h2:
        return 0.0
    q = 1.0 - r2 / h2
    return q * q * q


@wp.kernel
def bounds_of(x: wp.array[wp.vec3], phase: wp.array[wp.int32], wanted: wp.vec3i, lo: wp.array[float],
              hi: wp.array[float]):
    i = wp.tid()
    ph = phase[i]
    if wanted[wp.clamp(ph, 0, 2)] == 0:
        return
    for k in range(3):
        wp.atomic_min(lo, k, x[i][k])
        wp.atomic_max(hi, k, x[i][k])


@wp.kernel
def splat_fields(grid: wp.uint64, x: wp.array[wp.vec3], phase: wp.array[wp.int32], wanted: wp.vec3i,
                 origin: wp.vec3, cell: float, h: float, inv_c: float, nx: int, ny: int, nz: int,
                 field: wp.array4d[float]):
    """phi of every wanted phase at one grid node (a gather over the particle hash grid)."""
    tid = wp.tid()
    k = tid % nz
    j = (tid // nz) % ny
    i = tid // (ny * nz)
    p = origin + wp.vec3(float(i), float(j), float(k)) * cell
    h2 = h * h
    s = wp.vec3(0.0)
    for q in wp.hash_grid_query(grid, p, h):
        ph = phase[q]
        if ph >= 0 and ph <= 2:
            if wanted[ph] != 0:
                d = x[q] - p
                s[ph] = s[ph] + smooth_w(wp.dot(d, d), h2)
    for f in range(3):
        if wanted[f] != 0:
            field[f, i, j, k] = s[f] * inv_c


@wp.kernel
def vertex_normals(grid: wp.uint64, x: wp.array[wp.vec3], phase: wp.array[wp.int32], which: int, h: float,
                   verts: wp.array[wp.vec3], normals: wp.array[wp.vec3]):
    """Outward unit normal -grad(phi) at each vertex, summed from the particles of its phase."""
    v = wp.tid()
    p = verts[v]
    h2 = h * h
    g = wp.vec3(0.0)
    for q in wp.hash_grid_query(grid, p, h):
        if phase[q] == which:
            d = p - x[q]
            r2 = wp.dot(d, d)
            if r2 < h2:
                u = 1.0 - r2 / h2
                g = g - 6.0 / h2 * u * u * d  # grad of (1 - r^2/h^2)^3 with respect to p
    n = wp.length(g)
    if n > 0.0:
        normals[v] = -g / n
    else:
        normals[v] = wp.vec3(0.0, 0.0, 1.0)


@wp.kernel
def field_at_particles(grid: wp.uint64, x: wp.array[wp.vec3], phase: wp.array[wp.int32], which: int, h: float,
                       inv_c: float, out: wp.array[float]):
    """phi of phase `which` at each of its own particles (-1 for particles of other phases)."""
    i = wp.tid()
    if phase[i] != which:
        out[i] = -1.0
        return
    p = x[i]
    h2 = h * h
    s = float(0.0)
    for q in wp.hash_grid_query(grid, p, h):
        if phase[q] == which:
            d = x[q] - p
            s = s + smooth_w(wp.dot(d, d), h2)
    out[i] = s * inv_c


def _midpoint(v: list, mid: dict, a: int, b: int) -> int:
    """Index of the unit-sphere point between vertices a and b (made once per edge)."""
    key = (min(a, b), max(a, b))
    if key not in mid:
        c = v[a] + v[b]
        v.append(c / np.linalg.norm(c))
        mid[key] = len(v) - 1
    return mid[key]


def unit_sphere(subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """An octahedron subdivided and pushed onto the unit sphere: vertices, triangles (CCW outside)."""
    v = [np.array(p, float) for p in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))]
    tris = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]
    for _ in range(subdivisions):
        mid: dict = {}
        out = []
        for a, b, c in tris:
            ab, bc, ca = (_midpoint(v, mid, i, j) for i, j in ((a, b), (b, c), (c, a)))
            out += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
        tris = out
    return np.array(v, np.float32), np.array(tris, np.int32)


_SPHERE = unit_sphere(1)
_SV, _ST = _SPHERE[0].astype(np.float64), _SPHERE[1]
# the polyhedron's radius that gives it volume d^3 (a sphere's would be 0.62 d; the polyhedron
# inscribed in it holds 0.70 of that)
DROP_RADIUS_VOXELS = (1.0 / (np.einsum("ij,ij->i", _SV[_ST[:, 0]], np.cross(_SV[_ST[:, 1]], _SV[_ST[:, 2]])).sum()
                             / 6.0)) ** (1.0 / 3.0)


def lattice_sum(radius_voxels: float) -> float:
    """c: the sum of w over an infinite cubic lattice of unit spacing (support radius_voxels), so
    that phi = 1 at a lattice point inside a full block."""
    m = int(math.ceil(radius_voxels))
    r = np.arange(-m, m + 1, dtype=np.float64)
    r2 = r[:, None, None] ** 2 + r[None, :, None] ** 2 + r[None, None, :] ** 2
    q = np.clip(1.0 - r2 / radius_voxels**2, 0.0, None)
    return float(np.sum(q**3))


@dataclass
class Mesh:
    """One phase's surface on the host: vertices [m], triangles (indices into vertices, wound by
    marching cubes), unit outward vertex normals."""
    phase: str
    vertices: np.ndarray  # (V, 3) float32 [m], world
    triangles: np.ndarray  # (T, 3) int32, counter-clockwise seen from outside
    normals: np.ndarray  # (V, 3) float32
    n_drops: int = 0  # lone particles drawn as spheres of their own volume (part of the arrays above)

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

    def corners(self) -> np.ndarray:
        """(3 T, 3) float64: each triangle's three corners in turn (a triangle list) [m]."""
        return self.vertices[self.triangles.reshape(-1)].astype(np.float64)

    def enclosed_volume_m3(self) -> float:
        """|sum of signed tetrahedra (0, a, b, c)| [m^3]: the enclosed volume of a closed surface."""
        if not len(self.triangles):
            return 0.0
        v = self.vertices.astype(np.float64)[self.triangles]
        return abs(float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum()) / 6.0)

    def area_m2(self) -> float:
        if not len(self.triangles):
            return 0.0
        v = self.vertices.astype(np.float64)[self.triangles]
        return float(0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1).sum())

    def is_closed(self) -> bool:
        """Every edge shared by exactly two triangles (a watertight surface)."""
        if not len(self.triangles):
            return True
        t = self.triangles
        e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
        _, counts = np.unique(e, axis=0, return_counts=True)
        return bool(np.all(counts == 2))


@dataclass
class GridInfo:
    origin_m: tuple[float, float, float]
    cell_m: float
    shape: tuple[int, int, int]
    coarsened: bool  # the grid was coarser than asked, to keep within max_cells


class SurfaceBuilder:
    """Builds the iso-surfaces of chosen phases from particle positions on a device.

    options: the scene's ``surfaces`` settings (schema.SurfaceSettings); voxel_size_m: d."""

    def __init__(self, options, voxel_size_m: float, device=None):
        self.options = options
        self.d = float(voxel_size_m)
        self.device = wp.get_device(device)
        self.h = options.smoothing_radius_voxels * self.d
        self.inv_c = 1.0 / lattice_sum(options.smoothing_radius_voxels)
        self._grid = None
        self._bounds = wp.zeros(6, dtype=float, device=self.device)
        self._field = None
        self.last_grid: GridInfo | None = None

    def build(self, x: wp.array, phase: wp.array, n: int, phases=("ice", "water"),
              iso_levels: dict[str, float] | None = None) -> dict[str, Mesh]:
        """The surfaces of `phases` (names in PHASE_NAMES) of the first n particles of device
        arrays x (vec3) and phase (int32). A phase with no particles gets an empty mesh.
        iso_levels: per-phase levels instead of options.iso_level (e.g. a thin rigid shell)."""
        dev = self.device
        index = {v: k for k, v in PHASE_NAMES.items()}
        wanted = wp.vec3i(*(1 if PHASE_NAMES[k] in phases else 0 for k in range(3)))
        empty = {name: Mesh(name, np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32),
                            np.zeros((0, 3), np.float32)) for name in phases}
        if n == 0:
            return empty
        b = self._bounds
        b.assign(np.array([np.inf] * 3 + [-np.inf] * 3, np.float32))
        wp.launch(bounds_of, dim=n, inputs=[x, phase, wanted, b[0:3], b[3:6]], device=dev)
        lo, hi = np.split(b.numpy().astype(np.float64), 2)  # (the one host sync of a build)
        if not np.all(np.isfinite(lo)):
            return empty
        pad = self.h + 2.0 * self.d * self.options.cell_size_voxels
        lo, hi = lo - pad, hi + pad
        cell = self.options.cell_size_voxels * self.d
        shape = np.maximum(np.ceil((hi - lo) / cell).astype(np.int64) + 1, 2)
        coarsened = False
        if int(np.prod(shape)) > self.options.max_cells:
            cell = float(np.cbrt(np.prod(hi - lo) / self.options.max_cells))
            while True:  # (nodes are cells + 1 an axis: grow the cell until they fit)
                shape = np.maximum(np.ceil((hi - lo) / cell).astype(np.int64) + 1, 2)
                if int(np.prod(shape)) <= self.options.max_cells:
                    break
                cell *= 1.02
            coarsened = True
        nx, ny, nz = (int(s) for s in shape)
        self.last_grid = GridInfo(tuple(lo), cell, (nx, ny, nz), coarsened)
        if self._grid is None:
            self._grid = wp.HashGrid(128, 128, 128, device=dev)
        self._grid.build(x[:n], self.h)
        if self._field is None or self._field.shape != (3, nx, ny, nz):
            self._field = wp.zeros((3, nx, ny, nz), dtype=float, device=dev)
        wp.launch(splat_fields, dim=nx * ny * nz, device=dev, inputs=[
            self._grid.id, x, phase, wanted, wp.vec3(*lo), cell, self.h, self.inv_c, nx, ny, nz, self._field])
        upper = tuple(lo + cell * (shape - 1))
        out = {}
        for name in phases:
            k = index[name]
            level = (iso_levels or {}).get(name, self.options.iso_level)
            verts, tris = wp.geometry.IsoSurfaceMarchingCubes.extract(self._field[k], float(level),
                                                                      lower=tuple(lo), upper=upper)
            mesh = empty[name]
            if verts.shape[0] and tris.shape[0]:
                normals = wp.empty(verts.shape[0], dtype=wp.vec3, device=dev)
                wp.launch(vertex_normals, dim=verts.shape[0], device=dev,
                          inputs=[self._grid.id, x, phase, k, self.h, verts, normals])
                # Warp winds its triangles clockwise seen from the high side of the field: flip them so
                # that (b - a) x (c - a) points out of the phase, with the vertex normals
                tri = tris.numpy().reshape(-1, 3)[:, [0, 2, 1]].astype(np.int32)
                mesh = Mesh(name, verts.numpy(), np.ascontiguousarray(tri), normals.numpy())
            out[name] = self._with_drops(mesh, x, phase, n, k, level)
        return out

    def _with_drops(self, mesh: Mesh, x: wp.array, phase: wp.array, n: int, which: int, level: float) -> Mesh:
        """mesh plus a sphere of volume d^3 at each particle of `which` below `level` at its centre."""
        at = wp.empty(n, dtype=float, device=self.device)
        wp.launch(field_at_particles, dim=n, device=self.device,
                  inputs=[self._grid.id, x, phase, which, self.h, self.inv_c, at])
        phi = at.numpy()
        lone = np.flatnonzero((phi >= 0.0) & (phi < level))
        if not len(lone):
            return mesh
        centres = x[:n].numpy()[lone]
        sv, st = _SPHERE
        r = DROP_RADIUS_VOXELS * self.d
        v = (centres[:, None, :] + r * sv[None]).reshape(-1, 3).astype(np.float32)
        t = (st[None] + (len(mesh.vertices) + len(sv) * np.arange(len(lone)))[:, None, None]).reshape(-1, 3)
        nrm = np.tile(sv, (len(lone), 1))
        return Mesh(mesh.phase, np.vstack([mesh.vertices, v]), np.vstack([mesh.triangles, t]).astype(np.int32),
                    np.vstack([mesh.normals, nrm]).astype(np.float32), n_drops=len(lone))

    def build_from_host(self, positions: np.ndarray, phases_of: np.ndarray, phases=("ice", "water"),
                        iso_levels: dict[str, float] | None = None) -> dict[str, Mesh]:
        """The same from host arrays (a replayed cloud): one upload, then build()."""
        pos = np.ascontiguousarray(positions, np.float32).reshape(-1, 3)
        x = wp.array(pos, dtype=wp.vec3, device=self.device)
        ph = wp.array(np.ascontiguousarray(phases_of, np.int32), dtype=wp.int32, device=self.device)
        return self.build(x, ph, len(pos), phases, iso_levels)
