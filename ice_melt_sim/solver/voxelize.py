"""Voxelisation (paper Sec. 3): shapes become voxels on one world lattice, one particle per voxel.

All objects share one lattice with voxel centres at (i + 1/2) d, so that an ice cube resting on a
floor sits exactly one voxel above it and touching objects have face neighbours at distance d
(Eq. 1 and the exposed area dA rely on that). The inside test runs on the device: analytic for the
primitives, the fast winding number of ``wp.Mesh`` for meshes (robust to small defects, but we
still refuse meshes that are not closed, since "inside" is then not defined).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import warp as wp

from .transforms import rotation_matrix

wp.set_module_options({"enable_backward": False})

SHAPE_BOX, SHAPE_SPHERE, SHAPE_CYLINDER, SHAPE_CONE, SHAPE_OPEN_BOX, SHAPE_GLASS, SHAPE_MESH, SHAPE_CAPSULE = range(8)


class VoxelizeError(ValueError):
    pass


@wp.func
def inside_primitive(kind: int, p: wp.vec3, a: wp.vec4) -> bool:
    x = p[0]
    y = p[1]
    z = p[2]
    if kind == SHAPE_BOX:
        return wp.abs(x) <= a[0] and wp.abs(y) <= a[1] and wp.abs(z) <= a[2]
    if kind == SHAPE_SPHERE:
        return x * x + y * y + z * z <= a[0] * a[0]
    if kind == SHAPE_CYLINDER:
        return x * x + y * y <= a[0] * a[0] and wp.abs(z) <= a[1]
    if kind == SHAPE_CAPSULE:
        zc = wp.clamp(z, -a[1], a[1])  # nearest point of the axis segment
        return x * x + y * y + (z - zc) * (z - zc) <= a[0] * a[0]
    if kind == SHAPE_CONE:
        # base radius a0 at z = -a1, apex at z = +a1
        if wp.abs(z) > a[1]:
            return False
        r = a[0] * (a[1] - z) / (2.0 * a[1])
        return x * x + y * y <= r * r
    if kind == SHAPE_OPEN_BOX:
        outer = wp.abs(x) <= a[0] and wp.abs(y) <= a[1] and wp.abs(z) <= a[2]
        t = a[3]
        hollow = wp.abs(x) < a[0] - t and wp.abs(y) < a[1] - t and z > -a[2] + t
        return outer and not hollow
    if kind == SHAPE_GLASS:
        rr = x * x + y * y
        outer = rr <= a[0] * a[0] and wp.abs(z) <= a[1]
        ri = a[0] - a[2]
        hollow = rr < ri * ri and z > -a[1] + a[2]
        return outer and not hollow
    return False


@wp.kernel
def classify_cells(
    lo: wp.vec3i,
    dims: wp.vec3i,
    d: float,
    rot: wp.quat,
    trans: wp.vec3,
    kind: int,
    params: wp.vec4,
    mesh: wp.uint64,
    inside: wp.array[wp.int32],
):
    tid = wp.tid()
    nx = dims[0]
    ny = dims[1]
    i = tid % nx
    j = (tid // nx) % ny
    k = tid // (nx * ny)
    c = wp.vec3(
        (float(lo[0] + i) + 0.5) * d,
        (float(lo[1] + j) + 0.5) * d,
        (float(lo[2] + k) + 0.5) * d,
    )
    # world -> object frame. The tiny shift breaks ties for centres exactly on a face: a 5 cm
    # box at 1 cm voxels gets 5 voxels a side, not 6, wherever the lattice happens to fall.
    tie = 1.0e-4 * d
    p = wp.quat_rotate_inv(rot, c + wp.vec3(tie, tie, tie) - trans)
    ok = False
    if kind == SHAPE_MESH:
        q = wp.mesh_query_point_sign_winding_number(mesh, p, 1.0e6)
        if q.result:
            ok = q.sign < 0.0
    else:
        ok = inside_primitive(kind, p, params)
    inside[tid] = wp.where(ok, 1, 0)


@dataclass
class Voxels:
    ijk: np.ndarray  # (n, 3) int32 lattice indices; centre = (ijk + 0.5) d


def _shape_params(shape, base: Path):
    """(kind, params vec4, local half-extent for the bounding box, mesh or None)."""
    t = shape.type
    if t == "box":
        h = np.array(shape.size_m) / 2
        return SHAPE_BOX, (*h, 0.0), h, None
    if t == "sphere":
        r = shape.radius_m
        return SHAPE_SPHERE, (r, 0, 0, 0), np.array([r, r, r]), None
    if t == "cylinder":
        r, hh = shape.radius_m, shape.height_m / 2
        return SHAPE_CYLINDER, (r, hh, 0, 0), np.array([r, r, hh]), None
    if t == "capsule":
        r, hh = shape.radius_m, shape.height_m / 2
        return SHAPE_CAPSULE, (r, hh, 0, 0), np.array([r, r, hh + r]), None
    if t == "cone":
        r, hh = shape.radius_m, shape.height_m / 2
        return SHAPE_CONE, (r, hh, 0, 0), np.array([r, r, hh]), None
    if t == "open_box":
        h = np.array(shape.size_m) / 2
        return SHAPE_OPEN_BOX, (*h, shape.wall_thickness_m), h, None
    if t == "glass":
        r, hh = shape.radius_m, shape.height_m / 2
        return SHAPE_GLASS, (r, hh, shape.wall_thickness_m, 0), np.array([r, r, hh]), None
    if t == "mesh":
        verts, faces = load_closed_mesh(base / shape.path, shape.scale, shape.center)
        h = np.abs(verts).max(axis=0)
        return SHAPE_MESH, (0, 0, 0, 0), h, (verts, faces)
    raise VoxelizeError(f"unknown shape {t}")


MAX_MESH_BYTES = 512 << 20


def load_closed_mesh(path: Path, scale, center: bool) -> tuple[np.ndarray, np.ndarray]:
    import trimesh  # heavy import, only when a scene has a mesh

    if not path.exists():
        raise VoxelizeError(f"mesh file {path} does not exist")
    if not path.is_file():
        raise VoxelizeError(f"mesh file {path} is not a regular file")
    if path.stat().st_size > MAX_MESH_BYTES:
        raise VoxelizeError(f"mesh file {path} is larger than {MAX_MESH_BYTES} bytes")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except ImportError:  # trimesh reaching for an optional decoder on bytes it does not recognise
        raise VoxelizeError(f"mesh file {path} could not be read: not a mesh format trimesh knows") from None
    except Exception as e:  # trimesh raises many types for bad files
        raise VoxelizeError(f"mesh file {path} could not be read: {type(e).__name__}: {str(e)[:120]}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise VoxelizeError(f"mesh file {path} has no triangles")
    if not mesh.is_watertight:
        raise VoxelizeError(f"mesh file {path} is not closed (watertight); inside is undefined")
    verts = np.asarray(mesh.vertices, dtype=np.float64) * np.broadcast_to(np.asarray(scale, float), (3,))
    if center:
        verts = verts - (verts.min(axis=0) + verts.max(axis=0)) / 2
    return verts, np.asarray(mesh.faces, dtype=np.int32)


GLASS_WALL_VOXELS = math.sqrt(2.0)  # a glass's thinnest wall [voxels]: face-connected on the lattice (conservative_shape)


def conservative_shape(shape, d: float):
    """`shape` with every feature thinner than a voxel grown to one voxel, about its middle (a
    3 mm tray wall at 1 cm voxels: one layer of boundary particles where its middle is, instead of
    none or a layer only where the lattice happens to fall inside it), and a glass's wall to
    sqrt(2) voxels (GLASS_WALL_VOXELS). Returns (shape, what was grown, or None)."""
    t = shape.type
    grown = []

    def at_least(name, v, lo):
        if v < lo:
            grown.append(f"{name} {v:g} m")
            return lo
        return v
    if t == "box":
        size = [at_least(f"size_m[{k}]", v, d) for k, v in enumerate(shape.size_m)]
        new = shape.model_copy(update={"size_m": tuple(size)})
    elif t in ("sphere", "cylinder", "capsule", "cone", "glass"):
        # the farthest a lattice point can be from a centre is sqrt(3)/2 d, from an axis sqrt(2)/2 d
        upd = {"radius_m": at_least("radius_m", shape.radius_m, (0.866 if t == "sphere" else 0.708) * d)}
        if t != "sphere":
            upd["height_m"] = at_least("height_m", shape.height_m, d if t != "capsule" else 0.0)
        if t == "glass":
            # A curved wall one voxel thick is a ring of voxels that touch only along their edges
            # where it runs at 45 degrees to the lattice; water flows through those gaps (the Fig. 7
            # pour at 5 mm voxels lost half its water through its 5 mm glass by 2.5 s, none with
            # a 7 mm one). sqrt(2) d makes the ring face-connected everywhere.
            w, w_min = shape.wall_thickness_m, GLASS_WALL_VOXELS * d
            if w < w_min:  # grow the wall and the bottom about their middles
                grown.append(f"wall_thickness_m {w:g} m")
                upd["radius_m"] += (w_min - w) / 2
                upd["height_m"] += w_min - w
                upd["wall_thickness_m"] = w_min
        new = shape.model_copy(update=upd)
    elif t == "open_box":
        w = shape.wall_thickness_m
        new = shape
        if w < d:
            grown.append(f"wall_thickness_m {w:g} m")
            new = shape.model_copy(update={"size_m": tuple(v + (d - w) for v in shape.size_m), "wall_thickness_m": d})
    else:
        new = shape  # a mesh: voxelised as it is
    return new, (", ".join(grown) or None)


def voxelize_object(obj, d: float, base: Path, device, conservative: bool = False) -> np.ndarray:
    """Lattice indices (n, 3) of the voxels whose centres lie inside the object; conservative:
    features thinner than a voxel grown to one first (rigid objects: walls must not vanish)."""
    shape = conservative_shape(obj.shape, d)[0] if conservative else obj.shape
    kind, params, half, mesh_data = _shape_params(shape, base)
    R = rotation_matrix(obj.pose.orientation_xyzw)
    t = np.array(obj.pose.position_m)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    world = corners @ R.T + t
    lo = np.floor(world.min(axis=0) / d - 0.5).astype(np.int64) - 1
    hi = np.ceil(world.max(axis=0) / d - 0.5).astype(np.int64) + 1
    dims = hi - lo + 1
    n = int(np.prod(dims))
    if n > 200_000_000:
        raise VoxelizeError(f"object {obj.name}: {n} candidate voxels; voxel_size_m too small for its size")
    mesh = None
    mesh_id = wp.uint64(0)
    if mesh_data is not None:
        verts, faces = mesh_data
        mesh = wp.Mesh(points=wp.array(verts.astype(np.float32), dtype=wp.vec3, device=device),
                       indices=wp.array(faces.reshape(-1), dtype=wp.int32, device=device),
                       support_winding_number=True)
        mesh_id = mesh.id
    inside = wp.zeros(n, dtype=wp.int32, device=device)
    wp.launch(classify_cells, dim=n, device=device, inputs=[
        wp.vec3i(*lo.astype(int)), wp.vec3i(*dims.astype(int)), float(d),
        wp.quat(*obj.pose.orientation_xyzw), wp.vec3(*t), kind, wp.vec4(*params), mesh_id, inside])
    flat = np.nonzero(inside.numpy())[0]
    nx, ny = int(dims[0]), int(dims[1])
    ijk = np.stack([flat % nx, (flat // nx) % ny, flat // (nx * ny)], axis=1) + lo
    del mesh
    return ijk.astype(np.int32)


def voxelize_scene(objects, d: float, base: Path, device) -> list[np.ndarray]:
    """One (n_k, 3) index array per object. Where objects overlap, the earlier object keeps the
    voxel (a scene lists the floor before what rests on it, or not at all: overlaps are rare and
    reported by the caller as a count)."""
    taken: set[int] = set()
    out = []
    for k, obj in enumerate(objects):
        try:
            ijk = voxelize_object(obj, d, base, device, conservative=obj.material == "rigid")
        except VoxelizeError as e:
            raise VoxelizeError(f"objects.{k}.shape{'.path' if obj.shape.type == 'mesh' else ''} ({obj.name}): {e}") from None
        if len(ijk) == 0:
            raise VoxelizeError(f"objects.{k} ({obj.name}): yields no voxel at voxel_size_m={d}; "
                                "the object is smaller than a voxel")
        keys = _keys(ijk)
        if taken:
            fresh = np.fromiter((key not in taken for key in keys.tolist()), bool, len(keys))
            ijk, keys = ijk[fresh], keys[fresh]
            if len(ijk) == 0:
                raise VoxelizeError(f"objects.{k} ({obj.name}): lies entirely inside earlier objects")
        taken.update(keys.tolist())
        out.append(ijk)
    return out


def voxelize_colliders(colliders, object_voxels: list[np.ndarray], objects, d: float, base: Path,
                       device) -> list[np.ndarray]:
    """One (n_k, 3) index array per collider, voxelised at its initial pose on the same lattice as
    the objects (so a cube resting on a collider starts exactly one voxel above it). Colliders may
    overlap each other (they never interact), and they displace water (a spoon standing in a glass:
    the water's voxels they take are dropped from `object_voxels`, in place), but not ice or a rigid
    object: that would start with contact forces of many particle weights per voxel, so it is
    refused with both names."""
    owner = {}
    for k, ijk in enumerate(object_voxels):
        for key in _keys(ijk).tolist():
            owner[key] = k
    out = []
    displaced: dict[int, set] = {}
    for k, col in enumerate(colliders):
        try:
            ijk = voxelize_object(col, d, base, device, conservative=True)
        except VoxelizeError as e:
            raise VoxelizeError(f"colliders.{k}.shape{'.path' if col.shape.type == 'mesh' else ''} ({col.name}): {e}") from None
        if len(ijk) == 0:
            raise VoxelizeError(f"colliders.{k} ({col.name}): yields no voxel at voxel_size_m={d}; "
                                "the collider is smaller than a voxel")
        for key in _keys(ijk).tolist():
            hit = owner.get(key)
            if hit is None:
                continue
            if objects[hit].material != "water":
                raise VoxelizeError(f"colliders.{k} ({col.name}): overlaps objects.{hit} ({objects[hit].name}) "
                                    "at its initial pose; move it clear (a voxel apart is touching)")
            displaced.setdefault(hit, set()).add(key)
        out.append(ijk)
    for k, keys in displaced.items():
        keep = np.fromiter((key not in keys for key in _keys(object_voxels[k]).tolist()), bool, len(object_voxels[k]))
        if not keep.any():
            raise VoxelizeError(f"objects.{k} ({objects[k].name}): all its water is displaced by colliders")
        object_voxels[k] = object_voxels[k][keep]
    return out


def shell_mask(ijk: np.ndarray, depth: int, max_cells: int = 50_000_000) -> np.ndarray:
    """Which of one object's voxels (n, 3 lattice indices) lie within `depth` voxels of its
    outside: True where some voxel not of the object is at Chebyshev distance <= depth. The rest
    are its interior, which no particle outside the object reaches when depth exceeds every reach
    into a solid over d (model.shell_depth_voxels). An object whose bounding box holds more than
    max_cells voxels keeps all of them (the dense grid and its running sums take ~5 bytes a cell)."""
    n = len(ijk)
    if n == 0 or depth <= 0:
        return np.ones(n, bool)
    lo = ijk.min(axis=0) - (depth + 1)
    dims = ijk.max(axis=0) - lo + depth + 2
    if int(np.prod(dims.astype(np.int64))) > max_cells:
        return np.ones(n, bool)
    rel = ijk - lo
    empty = np.ones(tuple(int(v) for v in dims), bool)
    empty[rel[:, 0], rel[:, 1], rel[:, 2]] = False
    # within `depth` of an empty voxel, axis by axis (a cube's window is separable): the empty
    # voxels in a window 2 depth + 1 wide along each axis in turn, from running sums
    near = empty
    for a in range(3):
        size = near.shape[a]
        c = np.concatenate([np.zeros_like(np.take(near, [0], axis=a), dtype=np.int32),
                            np.cumsum(near, axis=a, dtype=np.int32)], axis=a)
        k = np.arange(size)
        hi = np.take(c, np.minimum(k + depth + 1, size), axis=a)
        lo_ = np.take(c, np.maximum(k - depth, 0), axis=a)
        near = hi > lo_
    return near[rel[:, 0], rel[:, 1], rel[:, 2]]


def _keys(ijk: np.ndarray) -> np.ndarray:
    o = ijk.astype(np.int64) + (1 << 20)
    return (o[:, 0] << 42) | (o[:, 1] << 21) | o[:, 2]


def shape_volume_m3(shape) -> float:
    """The volume of a shape [m^3] (a mesh: its bounding box, an upper bound), for estimating a
    scene's particle count before anything is voxelised or allocated."""
    t, pi = shape.type, math.pi
    if t == "box":
        return float(np.prod(shape.size_m))
    if t == "sphere":
        return 4.0 / 3.0 * pi * shape.radius_m**3
    if t == "cylinder":
        return pi * shape.radius_m**2 * shape.height_m
    if t == "capsule":
        return pi * shape.radius_m**2 * shape.height_m + 4.0 / 3.0 * pi * shape.radius_m**3
    if t == "cone":
        return pi * shape.radius_m**2 * shape.height_m / 3.0
    if t == "open_box":
        x, y, z = shape.size_m
        w = shape.wall_thickness_m
        return x * y * z - (x - 2 * w) * (y - 2 * w) * (z - w)
    if t == "glass":
        r, h, w = shape.radius_m, shape.height_m, shape.wall_thickness_m
        return pi * r * r * h - pi * (r - w) ** 2 * (h - w)
    return float("inf")  # a mesh: counted from its bounding box by the caller


def estimate_particles(scene) -> int:
    """About how many particles the scene's objects and colliders make (one per voxel of volume;
    the surface voxels make the count a few % off either way)."""
    d3 = scene.voxel_size_m**3
    n = 0.0
    for o in list(scene.objects) + list(scene.colliders):
        v = shape_volume_m3(o.shape)
        if not math.isfinite(v):  # a mesh: as many as its bounding box, at most (read no file here)
            v = 0.0
        n += v / d3
    return int(round(n))
