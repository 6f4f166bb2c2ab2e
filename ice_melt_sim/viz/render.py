"""A small headless renderer for the docs' pictures: a ray caster over triangle meshes, in Warp.

Why our own: it runs wherever the solver runs (Warp's CPU backend here, CUDA on a GPU) with no
display, no OpenGL/EGL and no new dependency; the surfaces it draws are already Warp arrays'
worth of triangles, and ``wp.Mesh`` gives a BVH and ``wp.mesh_query_ray``. It is for pictures,
not for interaction (rerun and RViz are the viewers).

What it draws: every mesh merged into one ``wp.Mesh`` with a material per triangle (RGB and
opacity); per pixel, front-to-back compositing through up to ``MAX_LAYERS`` surfaces (so ice shows
inside translucent water), Lambert shading from a key light with shadow rays plus a fill light
and ambient, a Blinn highlight on translucent surfaces (wet and icy things shine), smooth normals
interpolated from the vertices, and an optional checkered floor that takes shadows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import warp as wp

wp.set_module_options({"enable_backward": False})

MAX_LAYERS = 6


@dataclass
class Camera:
    position_m: tuple[float, float, float]
    look_at_m: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov_deg: float = 35.0  # vertical field of view

    @staticmethod
    def framing(lo, hi, direction=(1.0, -1.3, 0.8), fov_deg: float = 35.0, margin: float = 1.15) -> "Camera":
        """A camera looking at the box [lo, hi] from `direction`, far enough to see all of it."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        c = 0.5 * (lo + hi)
        r = 0.5 * float(np.linalg.norm(hi - lo)) * margin
        d = np.asarray(direction, float)
        d /= np.linalg.norm(d)
        dist = max(r / math.sin(math.radians(fov_deg) / 2), 1e-3)
        return Camera(tuple(c + d * dist), tuple(c), fov_deg=fov_deg)


@wp.func
def shade_normal(mesh: wp.uint64, normals: wp.array[wp.vec3], tri: wp.array[wp.int32], face: int, u: float,
                 v: float) -> wp.vec3:
    # Warp's barycentrics: p = u p0 + v p1 + (1 - u - v) p2
    n = (u * normals[tri[3 * face]] + v * normals[tri[3 * face + 1]]
         + (1.0 - u - v) * normals[tri[3 * face + 2]])
    ln = wp.length(n)
    if ln > 0.0:
        return n / ln
    return wp.vec3(0.0, 0.0, 1.0)


@wp.func
def in_shadow(mesh: wp.uint64, material: wp.array[wp.vec4], p: wp.vec3, light: wp.vec3, eps: float) -> float:
    """How much of the key light reaches p: 1 free, less behind opaque or translucent surfaces."""
    through = float(1.0)
    o = p + light * eps
    for _layer in range(3):
        q = wp.mesh_query_ray(mesh, o, light, 1.0e6)
        if not q.result:
            return through
        a = material[q.face][3]
        through = through * (1.0 - 0.8 * a)
        if through < 0.05:
            return 0.0
        o = o + light * (q.t + eps)
    return through


@wp.kernel
def cast(mesh: wp.uint64, normals: wp.array[wp.vec3], tri: wp.array[wp.int32], material: wp.array[wp.vec4],
         eye: wp.vec3, fwd: wp.vec3, right: wp.vec3, up: wp.vec3, tan_half: float, width: int, height: int,
         light: wp.vec3, floor_z: float, has_floor: int, checker_m: float, eps: float,
         image: wp.array2d[wp.vec3]):
    tid = wp.tid()
    px = tid % width
    py = tid // width
    aspect = float(width) / float(height)
    sx = (2.0 * (float(px) + 0.5) / float(width) - 1.0) * tan_half * aspect
    sy = (1.0 - 2.0 * (float(py) + 0.5) / float(height)) * tan_half
    d = wp.normalize(fwd + sx * right + sy * up)
    sky = wp.lerp(wp.vec3(0.93, 0.94, 0.96), wp.vec3(0.70, 0.76, 0.84), wp.clamp(0.5 + 0.5 * d[2], 0.0, 1.0))
    fill = wp.normalize(wp.vec3(-light[0], -light[1], 0.6))
    color = wp.vec3(0.0)
    acc = float(0.0)
    o = eye
    t_floor = float(1.0e30)
    if has_floor != 0 and d[2] < -1.0e-6:
        t_floor = (floor_z - eye[2]) / d[2]
    travelled = float(0.0)
    done = int(0)
    for _layer in range(MAX_LAYERS):
        if done == 0:
            q = wp.mesh_query_ray(mesh, o, d, 1.0e6)
            t_hit = float(1.0e30)
            if q.result:
                t_hit = travelled + q.t
            if t_floor < t_hit and t_floor > 0.0:
                pf = eye + d * t_floor
                cx = int(wp.floor(pf[0] / checker_m))
                cy = int(wp.floor(pf[1] / checker_m))
                base = wp.vec3(0.80, 0.80, 0.78)
                if (cx + cy) % 2 == 0:
                    base = wp.vec3(0.70, 0.70, 0.69)
                lit = 0.45 + 0.55 * in_shadow(mesh, material, pf, light, eps) * wp.max(light[2], 0.0)
                color = color + (1.0 - acc) * base * lit
                acc = 1.0
                done = 1
            elif q.result:
                p = o + d * q.t
                m = material[q.face]
                n = shade_normal(mesh, normals, tri, q.face, q.u, q.v)
                if wp.dot(n, d) > 0.0:
                    n = -n
                albedo = wp.vec3(m[0], m[1], m[2])
                key = wp.max(wp.dot(n, light), 0.0) * in_shadow(mesh, material, p, light, eps)
                c = albedo * (0.30 + 0.65 * key + 0.20 * wp.max(wp.dot(n, fill), 0.0))
                if m[3] < 0.99:  # translucent: a highlight
                    hv = wp.normalize(light - d)
                    c = c + wp.vec3(0.6) * wp.pow(wp.max(wp.dot(n, hv), 0.0), 60.0) * key
                color = color + (1.0 - acc) * m[3] * c
                acc = acc + (1.0 - acc) * m[3]
                travelled = travelled + q.t + eps
                o = p + d * eps
                if acc > 0.98:
                    done = 1
            else:
                done = 1
    color = color + (1.0 - acc) * sky
    image[py, px] = wp.vec3(wp.min(color[0], 1.0), wp.min(color[1], 1.0), wp.min(color[2], 1.0))


@dataclass
class Drawable:
    """A triangle mesh to draw: world vertices (V, 3), triangles (T, 3), vertex normals (V, 3)
    (None: flat, from the triangles), RGBA 0-255."""
    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray | None
    rgba: tuple[int, int, int, int]

    @staticmethod
    def of_mesh(mesh, rgba) -> "Drawable":
        return Drawable(mesh.vertices, mesh.triangles, mesh.normals, rgba)


def flat_normals(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals of a triangle mesh."""
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    n = np.zeros_like(v, dtype=np.float64)
    for k in range(3):
        np.add.at(n, t[:, k], fn)
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return (n / np.where(ln > 0, ln, 1.0)).astype(np.float32)


def disc(center, normal, radius: float, segments: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """A flat disc (a heat source) as vertices and triangles."""
    n = np.asarray(normal, float)
    n /= np.linalg.norm(n)
    a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    ang = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    rim = np.asarray(center)[None] + radius * (np.cos(ang)[:, None] * a + np.sin(ang)[:, None] * b)
    v = np.vstack([np.asarray(center)[None], rim]).astype(np.float32)
    t = np.array([[0, 1 + k, 1 + (k + 1) % segments] for k in range(segments)], np.int32)
    return v, t


def rectangle(center, x_axis, y_axis, size) -> tuple[np.ndarray, np.ndarray]:
    c, ax, ay = (np.asarray(u, float) for u in (center, x_axis, y_axis))
    hx, hy = 0.5 * size[0] * ax, 0.5 * size[1] * ay
    v = np.array([c - hx - hy, c + hx - hy, c + hx + hy, c - hx + hy], np.float32)
    return v, np.array([[0, 1, 2], [0, 2, 3]], np.int32)


def render(drawables: list[Drawable], camera: Camera, width: int = 480, height: int = 360, floor_z: float | None = None,
           light=(0.45, -0.35, 0.82), checker_m: float = 0.02, device=None, supersample: int = 2) -> np.ndarray:
    """(height, width, 3) uint8 image of the drawables seen by `camera`; supersample^2 rays a
    pixel, averaged (smooth edges, no moire on the far floor)."""
    device = wp.get_device(device)
    ss = max(1, int(supersample))
    width, height = width * ss, height * ss
    drawables = [d for d in drawables if len(d.triangles)]
    verts, tris, norms, mats = [], [], [], []
    base = 0
    for dr in drawables:
        v = np.asarray(dr.vertices, np.float32)
        t = np.asarray(dr.triangles, np.int32)
        verts.append(v)
        tris.append(t + base)
        norms.append(np.asarray(dr.normals, np.float32) if dr.normals is not None else flat_normals(v, t))
        mats.append(np.repeat(np.asarray(dr.rgba, np.float32)[None] / 255.0, len(t), axis=0))
        base += len(v)
    if not drawables:  # a degenerate triangle far away: the BVH needs one
        verts, tris = [np.full((3, 3), 1e6, np.float32)], [np.array([[0, 1, 2]], np.int32)]
        norms, mats = [np.tile([0.0, 0.0, 1.0], (3, 1)).astype(np.float32)], [np.zeros((1, 4), np.float32)]
    points = wp.array(np.vstack(verts), dtype=wp.vec3, device=device)
    indices = wp.array(np.vstack(tris).reshape(-1), dtype=wp.int32, device=device)
    mesh = wp.Mesh(points=points, indices=indices)
    normals = wp.array(np.vstack(norms), dtype=wp.vec3, device=device)
    material = wp.array(np.vstack(mats), dtype=wp.vec4, device=device)
    eye = np.asarray(camera.position_m, float)
    fwd = np.asarray(camera.look_at_m, float) - eye
    scale = float(np.linalg.norm(fwd))
    fwd /= scale
    right = np.cross(fwd, camera.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    lt = np.asarray(light, float)
    lt /= np.linalg.norm(lt)
    image = wp.zeros((height, width), dtype=wp.vec3, device=device)
    wp.launch(cast, dim=width * height, device=device, inputs=[
        mesh.id, normals, indices, material, wp.vec3(*eye), wp.vec3(*fwd), wp.vec3(*right), wp.vec3(*up),
        math.tan(math.radians(camera.fov_deg) / 2), width, height, wp.vec3(*lt),
        float(floor_z if floor_z is not None else 0.0), int(floor_z is not None), checker_m, 1e-5 * max(scale, 1e-3),
        image])
    img = image.numpy()
    if ss > 1:
        img = img.reshape(height // ss, ss, width // ss, ss, 3).mean(axis=(1, 3))
    return np.round(np.clip(img, 0, 1) ** (1 / 1.1) * 255).astype(np.uint8)


def save_png(image: np.ndarray, path) -> None:
    from PIL import Image

    Image.fromarray(image).save(str(path), optimize=True)


def save_gif(images: list[np.ndarray], path, fps: float = 12.0) -> None:
    from PIL import Image

    frames = [Image.fromarray(im).quantize(colors=128, method=Image.Quantize.MEDIANCUT) for im in images]
    frames[0].save(str(path), save_all=True, append_images=frames[1:], duration=int(round(1000 / fps)), loop=0,
                   optimize=True)


def render_scene(sim, camera: Camera, width: int, height: int, device=None) -> np.ndarray:
    """A picture of a simulation now (scene_drawables), the floor drawn where the domain's floor
    is: what runs off a tray or a plate falls there and is seen there."""
    return render(scene_drawables(sim)[0], camera, width, height, floor_z=float(sim.model.domain_lo[2]),
                  device=device)


def scene_drawables(sim, rigid_iso_level: float = 0.3) -> tuple[list[Drawable], np.ndarray, np.ndarray]:
    """What a picture of a simulation shows now: the ice and water surfaces, the rigid objects and
    colliders as surfaces of their particles (see-through grey; heaters orange), the heat sources as discs or
    rectangles (orange when on). Rigid shells are often one voxel thick, so their level is
    lower (rigid_iso_level). Returns (drawables, lo, hi): the box of everything drawn [m]."""
    from ..solver.frame import ROLE_HEATER
    from ..solver.transforms import quat_rotate
    from .colors import HEATER_ORANGE, PICTURE_RGBA, RIGID_GREY

    out = [Drawable.of_mesh(m, PICTURE_RGBA[k]) for k, m in sim.surfaces(("ice", "water")).items()]
    fr = sim.frame()  # (its particles and roles without the slots of drained water: readout_mask)
    p = fr.particles
    rigid = p["phase"] == 2
    heater = rigid & (fr.roles == ROLE_HEATER)
    builder = sim.surface_builder()
    for sel, rgb, alpha in ((rigid & ~heater, RIGID_GREY, PICTURE_RGBA["rigid"][3]), (heater, HEATER_ORANGE, 255)):
        if sel.any():
            m = builder.build_from_host(p["position"][sel], np.full(int(sel.sum()), 2, np.int32), phases=("rigid",),
                                        iso_levels={"rigid": rigid_iso_level})["rigid"]
            out.append(Drawable.of_mesh(m, (*(int(c) for c in rgb), alpha)))
    for s in sim.control.heat_sources:
        q = s.pose.orientation_xyzw
        c = np.asarray(s.pose.position_m, float)
        if s.shape == "disc":
            v, t = disc(c, quat_rotate(q, (0.0, 0.0, 1.0)), s.radius_m)
        else:
            v, t = rectangle(c, quat_rotate(q, (1.0, 0.0, 0.0)), quat_rotate(q, (0.0, 1.0, 0.0)), s.size_m)
        rgb = HEATER_ORANGE if s.enabled else np.array([120, 120, 120])
        out.append(Drawable(v, t, None, (*(int(x) for x in rgb), 255)))
    pts = [d.vertices for d in out if len(d.triangles)]
    allp = np.vstack(pts) if pts else np.asarray(p["position"])
    return out, allp.min(axis=0), allp.max(axis=0)
