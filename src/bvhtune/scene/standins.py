"""The seven procedural stand-ins for the paper's evaluation scenes (§5).

The paper benchmarks sponza, gallery, vokselia_spawn, conference, fireplace_room, buddha
and bmw-m6 ("car").  Their files cannot be downloaded here, so each is replaced by a
generator that keeps the property §5 gives the scene:

* **sponza, gallery, conference, fireplace_room** enclose the cameras, "so most of the
  lighting is indirect.  Light paths are therefore occluded and rays tend to bounce more
  often" (§5).  sponza is an atrium lit only by the sky through a roof opening, and mixes
  large wall triangles (two per wall, whatever the detail) with small detailed ones
  (fluted columns, drapes, plants), as §3.2 describes ("walls for instance have large
  triangles while detailed objects have smaller ones").
* **vokselia_spawn** "is a rather large, open world ... triangles are almost all of the same
  size because the world is composed of boxes" (§5): a voxel terrain of equal cubes (plus a
  few half-size flower cubes), split into 16 x 16-column chunks.
* **buddha** "contains a highly triangulated mesh, but it only occupies a portion of the
  viewport" (§5): one finely tessellated statue on a pedestal and a ground plane.
* **car** "is quite similar to buddha, being highly tesselated, but it also features two
  reflective planes that bounce rays back to the car" (§5): a tessellated car body with two
  mirror walls behind and beside it.

Each generator is deterministic: its random choices come from ``numpy.random.Generator``
objects seeded by ``(seed, component name)``, so the shapes do not depend on ``detail``,
which only sets tessellation and object counts.  The triangle count grows roughly linearly
with ``detail`` (``detail = 1`` is the modest default size; see :data:`GENERATORS`).  The
extent of every stand-in is fixed, so the camera control points in its scene file fit at
any detail.

A generator returns a :class:`StandIn`: the triangles, a mesh per triangle and a *material
slot* name per triangle.  The scene file defines a material for every slot the generator
uses (an undefined slot is an error naming the file and the slot).  All geometry is built
with vectorised numpy; closed objects are wound with outward normals, room shells with
inward ones, and no generator emits a zero-area triangle.
"""

from __future__ import annotations

import inspect
import math
import zlib
from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["StandIn", "GENERATORS", "generate", "generator_settings"]


@dataclass(frozen=True)
class StandIn:
    """Output of a generator: float64 vertices (V,3), int64 triangles (T,3), the mesh
    index (T,) into ``mesh_names`` and the material-slot index (T,) into ``slots``."""

    vertices: np.ndarray
    triangles: np.ndarray
    triangle_mesh: np.ndarray
    mesh_names: list[str]
    triangle_slot: np.ndarray
    slots: list[str]


# ----------------------------------------------------------------------------- building
class _Builder:
    """Collects geometry parts, each with a mesh and a material slot."""

    def __init__(self):
        self._parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, int]] = []
        self.mesh_names: list[str] = []
        self._mesh_ids: dict[str, int] = {}
        self.slots: list[str] = []
        self._slot_ids: dict[str, int] = {}

    def mesh(self, name: str) -> int:
        if name not in self._mesh_ids:
            self._mesh_ids[name] = len(self.mesh_names)
            self.mesh_names.append(name)
        return self._mesh_ids[name]

    def _slot(self, name: str) -> int:
        if name not in self._slot_ids:
            self._slot_ids[name] = len(self.slots)
            self.slots.append(name)
        return self._slot_ids[name]

    def add(self, part: tuple[np.ndarray, np.ndarray], mesh, slot: str) -> None:
        """Add ``part = (vertices, triangles)``; ``mesh`` is a name, or an int array of mesh
        ids (from :meth:`mesh`) per triangle."""
        vertices, triangles = part
        if len(triangles) == 0:
            return
        if isinstance(mesh, str):
            mesh_ids = np.full(len(triangles), self.mesh(mesh), dtype=np.int64)
        else:
            mesh_ids = np.asarray(mesh, dtype=np.int64)
        self._parts.append((vertices, triangles, mesh_ids, self._slot(slot)))

    def result(self) -> StandIn:
        v_counts = [len(p[0]) for p in self._parts]
        offsets = np.concatenate([[0], np.cumsum(v_counts)[:-1]]).astype(np.int64)
        vertices = np.concatenate([p[0] for p in self._parts]).astype(np.float64)
        triangles = np.concatenate([p[1] + o for p, o in zip(self._parts, offsets)])
        mesh = np.concatenate([p[2] for p in self._parts])
        slot = np.concatenate([np.full(len(p[1]), p[3], dtype=np.int64) for p in self._parts])
        return StandIn(vertices, triangles.astype(np.int64), mesh, list(self.mesh_names),
                       slot, list(self.slots))


def _component_rng(seed: int, component: str) -> np.random.Generator:
    """A generator for one component, so components stay the same when others change."""
    return np.random.default_rng([int(seed), zlib.crc32(component.encode())])


def _res(base: float, detail: float, minimum: int = 3) -> int:
    """A 1-D tessellation resolution: two of them multiply to ~ ``base**2 * detail``."""
    return max(minimum, int(round(base * math.sqrt(detail))))


def _setting_int(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"setting {name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _setting_float(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value <= 0:
        raise ValueError(f"setting {name} must be a positive number, got {value!r}")
    return float(value)


def _rotation(axis, angle: float) -> np.ndarray:
    """Rotation matrix about ``axis`` by ``angle`` radians (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def _place(part, rotation=None, offset=(0.0, 0.0, 0.0), scale=1.0):
    """Scale, rotate, then translate a part."""
    v, t = part
    v = v * np.asarray(scale, dtype=np.float64)
    if rotation is not None:
        v = v @ np.asarray(rotation).T
    return v + np.asarray(offset, dtype=np.float64), t


# ---------------------------------------------------------------------------- primitives
def _grid(origin, edge_u, edge_v, nu: int = 1, nv: int = 1, height=None):
    """A parallelogram split into nu x nv quads (2 triangles each), facing ``edge_u x
    edge_v``.  ``height(u, v)`` (u, v in [0, 1]) displaces it along that normal."""
    origin, edge_u, edge_v = (np.asarray(x, dtype=np.float64) for x in (origin, edge_u, edge_v))
    u = np.linspace(0.0, 1.0, nu + 1)
    v = np.linspace(0.0, 1.0, nv + 1)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    vertices = origin + uu[..., None] * edge_u + vv[..., None] * edge_v
    if height is not None:
        normal = np.cross(edge_u, edge_v)
        normal /= np.linalg.norm(normal)
        vertices = vertices + height(uu, vv)[..., None] * normal
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = (i * (nv + 1) + j).reshape(-1)
    b, c, d = a + (nv + 1), a + 1, a + nv + 2
    triangles = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    return vertices.reshape(-1, 3), triangles


def _quad(p0, p1, p3):
    """One quad (two triangles) with corners p0, p1, p0 + (p1 - p0) + (p3 - p0), p3;
    it faces ``(p1 - p0) x (p3 - p0)``."""
    p0 = np.asarray(p0, dtype=np.float64)
    return _grid(p0, np.asarray(p1) - p0, np.asarray(p3) - p0)


def _make_box_table():
    """Corner index triangles of a box with outward normals (corner bit 0 = x, 1 = y, 2 = z)."""
    corners = np.array([[(c >> 0) & 1, (c >> 1) & 1, (c >> 2) & 1] for c in range(8)], float)
    faces = []
    for axis in range(3):
        for side in (0, 1):
            quad = [c for c in range(8) if (c >> axis) & 1 == side]  # 4 corners of the face
            # order them around the face: sort by angle in the face plane
            p = corners[quad] - corners[quad].mean(axis=0)
            u, w = [(axis + 1) % 3, (axis + 2) % 3]
            order = np.argsort(np.arctan2(p[:, w], p[:, u]))
            q = [quad[k] for k in order]
            for tri in ([q[0], q[1], q[2]], [q[0], q[2], q[3]]):
                n = np.cross(corners[tri[1]] - corners[tri[0]], corners[tri[2]] - corners[tri[0]])
                outward = (1 if side else -1)
                if np.sign(n[axis]) != outward:
                    tri = [tri[0], tri[2], tri[1]]
                faces.append(tri)
    return corners, np.array(faces, dtype=np.int64)


_BOX_CORNERS, _BOX_TRIANGLES = _make_box_table()


def _boxes(lo, hi, inward: bool = False):
    """N axis-aligned boxes (12 triangles each, outward normals unless ``inward``)."""
    lo = np.asarray(lo, dtype=np.float64).reshape(-1, 3)
    hi = np.asarray(hi, dtype=np.float64).reshape(-1, 3)
    n = len(lo)
    vertices = lo[:, None, :] + _BOX_CORNERS[None] * (hi - lo)[:, None, :]
    table = _BOX_TRIANGLES[:, ::-1] if inward else _BOX_TRIANGLES
    triangles = table[None] + 8 * np.arange(n)[:, None, None]
    return vertices.reshape(-1, 3), triangles.reshape(-1, 3)


def _ring_mesh(rings: np.ndarray, bottom, top):
    """Close a stack of rings (K, S, 3), ordered bottom to top with the angle running from
    +x towards +z, into a watertight surface with fans to the ``bottom`` and ``top`` points.
    Normals point outwards for rings around an axis through the two points."""
    k, s = rings.shape[:2]
    vertices = np.concatenate([rings.reshape(-1, 3), np.asarray([bottom, top], np.float64)])
    ring = np.arange(k - 1)[:, None] * s
    seg = np.arange(s)[None, :]
    a = (ring + seg).reshape(-1)
    b = (ring + (seg + 1) % s).reshape(-1)
    c, d = a + s, b + s
    sides = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
    bottom_index, top_index = k * s, k * s + 1
    first = np.arange(s)
    bottom_fan = np.stack([np.full(s, bottom_index), first, (first + 1) % s], 1)
    last = (k - 1) * s + first
    top_fan = np.stack([np.full(s, top_index), (k - 1) * s + (first + 1) % s, last], 1)
    return vertices, np.concatenate([sides, bottom_fan, top_fan])


def _lathe(profile_y, profile_r, segments: int, modulation=None):
    """Surface of revolution about the y axis: ring k has height ``profile_y[k]`` and radius
    ``profile_r[k]`` (times ``modulation(y, phi)`` when given), closed by flat caps."""
    y = np.asarray(profile_y, dtype=np.float64)
    r = np.asarray(profile_r, dtype=np.float64)
    phi = 2.0 * math.pi * np.arange(segments) / segments
    radius = np.broadcast_to(r[:, None], (len(r), segments))
    if modulation is not None:
        radius = radius * modulation(y[:, None], phi[None, :])
    rings = np.stack([radius * np.cos(phi), np.broadcast_to(y[:, None], radius.shape),
                      radius * np.sin(phi)], axis=-1)
    return _ring_mesh(rings, (0.0, y[0], 0.0), (0.0, y[-1], 0.0))


def _radial(radius_of_direction: Callable[[np.ndarray], np.ndarray], n_lat: int, n_lon: int):
    """A closed star-shaped surface around the origin: the point in unit direction ``d`` is
    at distance ``radius_of_direction(d)``.  Latitude rings exclude the poles (pole fans
    instead), so there are no degenerate triangles."""
    theta = math.pi * np.arange(n_lat - 1, 0, -1) / n_lat  # from near -y (bottom) to near +y
    phi = 2.0 * math.pi * np.arange(n_lon) / n_lon
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    dirs = np.stack([st * np.cos(phi), np.broadcast_to(ct, (len(theta), n_lon)),
                     st * np.sin(phi)], axis=-1)
    rings = dirs * radius_of_direction(dirs)[..., None]
    poles = np.array([[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    pr = radius_of_direction(poles)
    return _ring_mesh(rings, poles[0] * pr[0], poles[1] * pr[1])


def _superellipsoid(half_size, exponent: float, bumps=None):
    """Radius function of the superellipsoid |x/a|^p + |y/b|^p + |z/c|^p = 1 (a rounded box
    for large p), optionally multiplied by ``bumps(d)``."""
    a = np.asarray(half_size, dtype=np.float64)

    def radius(d):
        r = np.sum(np.abs(d / a) ** exponent, axis=-1) ** (-1.0 / exponent)
        return r * bumps(d) if bumps is not None else r

    return radius


def _wave_noise(rng: np.random.Generator, waves: int, amplitude: float, frequency: float):
    """A smooth deterministic noise field: a sum of ``waves`` random plane waves over 3-D
    points, amplitudes falling as 1/k.  Returns a function of (..., 3) points."""
    directions = rng.normal(size=(waves, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    k = np.arange(1, waves + 1)
    freqs = frequency * (1.0 + rng.uniform(0.0, 1.0, waves) * k)
    phases = rng.uniform(0.0, 2.0 * math.pi, waves)
    amps = amplitude / k

    def noise(p):
        x = np.asarray(p) @ (directions * freqs[:, None]).T + phases
        return np.sin(x) @ amps

    return noise


def _room_shell(builder: _Builder, lo, hi, slots=("floor", "ceiling", "wall"), skip=()):
    """Floor, ceiling and four walls of an axis-aligned room, two triangles each, facing
    inwards.  Walls named in ``skip`` ("x-", "x+", "z-", "z+", "ceiling") are left out so the
    caller can build them with openings."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    floor_slot, ceiling_slot, wall_slot = slots
    builder.add(_quad((x0, y0, z0), (x0, y0, z1), (x1, y0, z0)), "floor", floor_slot)
    if "ceiling" not in skip:
        builder.add(_quad((x0, y1, z0), (x1, y1, z0), (x0, y1, z1)), "ceiling", ceiling_slot)
    walls = {
        "x-": _quad((x0, y0, z0), (x0, y1, z0), (x0, y0, z1)),
        "x+": _quad((x1, y0, z0), (x1, y0, z1), (x1, y1, z0)),
        "z-": _quad((x0, y0, z0), (x1, y0, z0), (x0, y1, z0)),
        "z+": _quad((x0, y0, z1), (x0, y1, z1), (x1, y0, z1)),
    }
    for name, part in walls.items():
        if name not in skip:
            builder.add(part, f"wall_{name}", wall_slot)


def _frame_with_hole(builder, mesh, slot, axis_point, u_range, v_range, hole_u, hole_v,
                     plane: str, facing: int):
    """A wall in plane x = c (``plane="x"``) or z = c with a rectangular hole, as four quads
    (large triangles); ``facing`` is the sign of the normal along the plane's axis."""
    u0, u1 = u_range
    v0, v1 = v_range
    hu0, hu1 = hole_u
    hv0, hv1 = hole_v
    pieces = [(u0, u1, v0, hv0), (u0, u1, hv1, v1), (u0, hu0, hv0, hv1), (hu1, u1, hv0, hv1)]
    for a0, a1, b0, b1 in pieces:
        if plane == "z":  # u = x, v = y
            p0, pu, pv = (a0, b0, axis_point), (a1, b0, axis_point), (a0, b1, axis_point)
            part = _quad(p0, pu, pv) if facing > 0 else _quad(p0, pv, pu)
        else:  # plane x: u = z, v = y
            p0, pu, pv = (axis_point, b0, a0), (axis_point, b0, a1), (axis_point, b1, a0)
            part = _quad(p0, pv, pu) if facing > 0 else _quad(p0, pu, pv)
        builder.add(part, mesh, slot)


# ---------------------------------------------------------------------------- generators
def sponza(seed: int = 0, detail: float = 1.0, columns_per_side: int = 10) -> StandIn:
    """Atrium 36 x 15 x 14 m with two storeys of fluted columns, drapes and plants, lit by the
    sky through a roof opening (§5: encloses the cameras; §3.2: large wall triangles next to
    small detailed ones).  Slots: floor, wall, column, drape_red, drape_green, drape_blue,
    pot, leaf."""
    columns_per_side = _setting_int(columns_per_side, "columns_per_side", 2)
    b = _Builder()
    x0, x1, z0, z1, height = -18.0, 18.0, -7.5, 7.5, 14.0
    _room_shell(b, (x0, 0.0, z0), (x1, height, z1), slots=("floor", "wall", "wall"),
                skip=("ceiling",))
    # roof with an opening over the court: four large quads facing down
    ox0, ox1, oz0, oz1 = -12.0, 12.0, -3.0, 3.0
    for (a0, a1, c0, c1) in [(x0, x1, z0, oz0), (x0, x1, oz1, z1), (x0, ox0, oz0, oz1),
                             (ox1, x1, oz0, oz1)]:
        b.add(_quad((a0, height, c0), (a1, height, c0), (a0, height, c1)), "roof", "wall")
    # upper galleries: slabs over the arcades (thick boxes, large triangles)
    for sign in (-1.0, 1.0):
        zin, zout = sorted((sign * 3.6, sign * 7.5))
        b.add(_boxes([(x0, 6.0, zin)], [(x1, 6.8, zout)]), f"gallery_floor_{sign:+.0f}", "wall")
        b.add(_boxes([(x0, 11.6, zin)], [(x1, 12.2, zout)]), f"gallery_roof_{sign:+.0f}", "wall")
    # fluted columns: plinth, shaft with 16 flutes, flared capital (small triangles)
    k_profile, segments = _res(24, detail, 4), _res(32, detail, 8)
    t = np.linspace(0.0, 1.0, k_profile)
    base_r = np.interp(t, [0, 0.06, 0.08, 0.12, 0.85, 0.92, 1.0],
                       [0.55, 0.55, 0.45, 0.38, 0.34, 0.5, 0.55])
    flutes = lambda y, phi: 1.0 + 0.05 * np.cos(16 * phi) * ((y > 0.12) & (y < 0.85))
    column = _lathe(t, base_r, segments, modulation=flutes)
    xs = np.linspace(x0 + 3.0, x1 - 3.0, int(columns_per_side))
    for level, (y_base, y_top, scale_r) in enumerate([(0.0, 6.0, 1.0), (6.8, 11.6, 0.8)]):
        for sign in (-1.0, 1.0):
            for i, x in enumerate(xs):
                v, tri = column
                v = v * np.array([scale_r, y_top - y_base, scale_r]) + (x, y_base, sign * 3.9)
                b.add((v, tri), f"column_{level}_{sign:+.0f}_{i}", "column")
    # drapes hanging between the upper columns, folded (many small triangles)
    rng = _component_rng(seed, "sponza.drapes")
    nu, nv = _res(24, detail, 2), _res(16, detail, 2)
    colours = ("drape_red", "drape_green", "drape_blue")
    for sign in (-1.0, 1.0):
        for i in range(len(xs) - 1):
            xa, xb = xs[i] + 0.5, xs[i + 1] - 0.5
            folds, phase = rng.uniform(3.0, 6.0), rng.uniform(0, 2 * math.pi)

            def fold(u, v, f=folds, p=phase):  # folds deepen towards the hem (v = 0)
                return 0.12 * np.sin(2 * math.pi * f * u + p) * (1.4 - v)

            # hanging from y = 11.2 down to 7.2, facing the court (normal towards z = 0)
            p0, across, down = (xa, 7.2, sign * 3.3), (xb - xa, 0.0, 0.0), (0.0, 4.0, 0.0)
            if sign > 0:  # across x down = -z
                part = _grid(p0, down, across, nv, nu, lambda a, c: fold(c, a))
            else:
                part = _grid(p0, across, down, nu, nv, fold)
            b.add(part, f"drape_{sign:+.0f}_{i}", colours[i % 3])
    # plants in pots along the court
    rng = _component_rng(seed, "sponza.plants")
    kp, sp = _res(16, detail, 3), _res(24, detail, 6)
    pot_t = np.linspace(0.0, 1.0, kp)
    pot = _lathe(pot_t * 0.8, 0.25 + 0.2 * np.sin(pot_t * math.pi * 0.9), sp)
    for i, x in enumerate(np.linspace(-10.0, 10.0, 6)):
        b.add(_place(pot, offset=(x, 0.0, 0.0)), f"plant_{i}", "pot")
        noise = _wave_noise(rng, 12, 0.18, 3.0)
        leaf = _radial(lambda d: 0.7 * (1.0 + noise(d)), _res(24, detail, 4), _res(32, detail, 6))
        b.add(_place(leaf, offset=(x, 1.45, 0.0), scale=(1.0, 0.8, 1.0)), f"plant_{i}", "leaf")
    return b.result()


def gallery(seed: int = 0, detail: float = 1.0, sculptures: int = 8) -> StandIn:
    """Closed gallery 24 x 5 x 14 m with partition walls, framed paintings, and finely
    tessellated sculptures (marble, bronze, glass) on pedestals, lit by six ceiling panels
    (§5: encloses the cameras).  Slots: floor, ceiling, wall, light, frame, canvas_a,
    canvas_b, canvas_c, plaster, marble, bronze, glass."""
    sculptures = _setting_int(sculptures, "sculptures", 0)
    b = _Builder()
    lo, hi = (-12.0, 0.0, -7.0), (12.0, 5.0, 7.0)
    _room_shell(b, lo, hi, slots=("floor", "ceiling", "wall"))
    for i, x in enumerate((-4.0, 4.0)):
        b.add(_boxes([(x - 0.15, 0.0, -3.0)], [(x + 0.15, 3.6, 3.0)]), f"partition_{i}", "wall")
    # ceiling light panels facing down, just below the ceiling
    for i, (x, z) in enumerate((x, z) for x in (-8.0, 0.0, 8.0) for z in (-3.5, 3.5)):
        b.add(_quad((x - 1.0, 4.95, z - 0.5), (x + 1.0, 4.95, z - 0.5), (x - 1.0, 4.95, z + 0.5)),
              f"light_{i}", "light")
    # paintings: a frame box with a canvas quad in front of it
    rng = _component_rng(seed, "gallery.paintings")
    canvases = ("canvas_a", "canvas_b", "canvas_c")
    spots = [(x, -7.0, +1) for x in (-9.0, -5.0, 0.0, 5.0, 9.0)] + \
            [(x, 7.0, -1) for x in (-9.0, -5.0, 0.0, 5.0, 9.0)]
    for i, (x, z, facing) in enumerate(spots):
        w, h = rng.uniform(1.0, 2.0), rng.uniform(0.8, 1.4)
        zf = z + facing * 0.06
        b.add(_boxes([(x - w / 2 - 0.08, 1.7 - 0.08, min(z, zf))],
                     [(x + w / 2 + 0.08, 1.7 + h + 0.08, max(z, zf))]), f"painting_{i}", "frame")
        zc = zf + facing * 0.005
        p0, pu, pv = (x - w / 2, 1.7, zc), (x + w / 2, 1.7, zc), (x - w / 2, 1.7 + h, zc)
        b.add(_quad(p0, pu, pv) if facing > 0 else _quad(p0, pv, pu), f"painting_{i}",
              canvases[i % 3])
    # sculptures on pedestals: noisy star-shaped blobs, tessellated with detail
    rng = _component_rng(seed, "gallery.sculptures")
    n_lat, n_lon = _res(48, detail, 4), _res(96, detail, 6)
    kinds = ("marble", "bronze", "glass")
    positions = [(x, z) for x in (-9.5, -6.5, 6.5, 9.5) for z in (-3.0, 3.0)]
    for i in range(int(sculptures)):
        x, z = positions[i % len(positions)]
        x += 0.0 if i < len(positions) else rng.uniform(-1, 1)
        b.add(_boxes([(x - 0.4, 0.0, z - 0.4)], [(x + 0.4, 1.0, z + 0.4)]), f"pedestal_{i}",
              "plaster")
        noise = _wave_noise(rng, 16, 0.25, 2.5)
        stretch = rng.uniform(0.7, 1.4, 3)
        blob = _radial(lambda d, n=noise, s=stretch: 0.35 * np.linalg.norm(d * s, axis=-1)
                       * np.exp(n(d)), n_lat, n_lon)
        b.add(_place(blob, offset=(x, 1.55, z)), f"sculpture_{i}", kinds[i % 3])
    # benches
    for i, x in enumerate((-8.0, 0.0, 8.0)):
        b.add(_boxes([(x - 1.0, 0.0, -0.3)], [(x + 1.0, 0.45, 0.3)]), f"bench_{i}", "plaster")
    return b.result()


def vokselia_spawn(seed: int = 0, detail: float = 1.0, world_size: float = 160.0) -> StandIn:
    """Open voxel world: a terrain of equal cubes (grass, dirt, stone, sand, water, trees),
    a few half-size flower cubes and a few glowing cubes (area lights), under the sky; one
    mesh per 16 x 16-column chunk (§5: "triangles are almost all of the same size").
    ``world_size`` (m) is fixed, so ``detail`` sets the voxel size (2.5 m at detail 1);
    column tops are rounded down to whole voxels, and trees (6 voxels tall) only grow when
    voxels are at most 4 m, so cameras above the terrain stay free at any detail.  Slots:
    grass, dirt, stone, sand, water, wood, leaves, flower, glow."""
    world_size = _setting_float(world_size, "world_size")
    b = _Builder()
    columns = _res(64, detail, 8)
    size = float(world_size) / columns  # voxel edge length
    half = 0.5 * float(world_size)
    rng = _component_rng(seed, "vokselia.terrain")
    # terrain height (m): a few random plane waves at hill, ridge and bump scales
    centres = -half + size * (np.arange(columns) + 0.5)
    gx, gz = np.meshgrid(centres, centres, indexing="ij")
    height_m = np.full(gx.shape, 7.0)
    for wavelength, amplitude in ((70.0, 7.0), (31.0, 3.5), (13.0, 1.5)):
        for _ in range(2):
            angle, phase = rng.uniform(0, 2 * math.pi), rng.uniform(0, 2 * math.pi)
            proj = gx * math.cos(angle) + gz * math.sin(angle)
            height_m += amplitude * np.sin(2 * math.pi * proj / wavelength + phase)
    # column tops in voxels, rounded *down* so the voxel ground never rises above the
    # metric terrain: a camera placed above the terrain stays above it at every detail
    h = np.floor(np.maximum(height_m, 0.5) / size).astype(np.int64)
    water_level = int(math.floor(4.5 / size))
    # visible voxels of each column: from below its lowest neighbour up to its top
    # (voxel level k spans k*size .. (k+1)*size; a column of top 0 has its voxel at -1)
    padded = np.pad(h, 1, mode="edge")
    lowest_nb = np.minimum.reduce([padded[:-2, 1:-1], padded[2:, 1:-1],
                                   padded[1:-1, :-2], padded[1:-1, 2:]])
    bottom = np.minimum(h, lowest_nb) - 1
    counts = (h - bottom).reshape(-1)
    ci = np.repeat(np.arange(columns * columns), counts)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    level = bottom.reshape(-1)[ci] + (np.arange(len(ci)) - starts[ci])
    ix, iz = np.divmod(ci, columns)
    top = level == h.reshape(-1)[ci] - 1
    depth = h.reshape(-1)[ci] - 1 - level
    material = np.where(top & (level >= water_level + 1), 0,            # grass
                np.where(top, 3,                                          # sand at the shore
                np.where(depth <= 2, 1, 2)))                              # dirt, then stone
    chunk = lambda x, z: (x // 16) * ((columns + 15) // 16) + (z // 16)
    chunk_names = [b.mesh(f"chunk_{i}_{j}") for i in range((columns + 15) // 16)
                   for j in range((columns + 15) // 16)]
    chunk_ids = np.asarray(chunk_names)[chunk(ix, iz)]

    def voxels(vx, vy, vz, scale=1.0):
        lo = np.stack([(vx - columns / 2) * size, vy * size, (vz - columns / 2) * size], 1)
        inset = 0.5 * (1.0 - scale) * size
        lo = lo + np.array([inset, 0.0, inset])
        return _boxes(lo, lo + np.array([scale * size, scale * size, scale * size]))

    for m, slot in enumerate(("grass", "dirt", "stone", "sand")):
        sel = material == m
        if sel.any():
            b.add(voxels(ix[sel], level[sel], iz[sel]), np.repeat(chunk_ids[sel], 12), slot)
    # water: one layer of water cubes over the columns below the water level
    wx, wz = np.nonzero(h < water_level)
    if len(wx):
        b.add(voxels(wx, np.full(len(wx), water_level - 1), wz),
              np.repeat(np.asarray(chunk_names)[chunk(wx, wz)], 12), "water")
    # trees on grass: a trunk of 4 cubes and a 3 x 3 x 2 crown plus a top cube
    rng = _component_rng(seed, "vokselia.trees")
    inner = np.zeros_like(h, dtype=bool)
    inner[1:-1, 1:-1] = True  # keep crowns inside the world
    grass_x, grass_z = np.nonzero((h >= water_level + 2) & inner)
    # trees are 6 voxels tall: only where voxels are small enough (<= 4 m) for trees
    n_trees = min(len(grass_x), max(1, columns * columns // 150)) if size <= 4.0 else 0
    pick = rng.choice(len(grass_x), size=n_trees, replace=False) if n_trees else np.array([], int)
    tx, tz = grass_x[pick], grass_z[pick]
    ty = h[tx, tz]
    trunk_y = ty[:, None] + np.arange(4)[None]
    b.add(voxels(np.repeat(tx, 4), trunk_y.reshape(-1), np.repeat(tz, 4)),
          np.repeat(np.asarray(chunk_names)[chunk(np.repeat(tx, 4), np.repeat(tz, 4))], 12), "wood")
    crown = np.array([(dx, dy, dz) for dy in (3, 4) for dx in (-1, 0, 1) for dz in (-1, 0, 1)
                      if not (dx == 0 and dz == 0 and dy == 3)] + [(0, 5, 0)])
    lx = (tx[:, None] + crown[None, :, 0]).reshape(-1)
    ly = (ty[:, None] + crown[None, :, 1]).reshape(-1)
    lz = (tz[:, None] + crown[None, :, 2]).reshape(-1)
    lcx, lcz = np.clip(lx, 0, columns - 1), np.clip(lz, 0, columns - 1)
    b.add(voxels(lx, ly, lz), np.repeat(np.asarray(chunk_names)[chunk(lcx, lcz)], 12), "leaves")
    # flowers: half-size cubes on 1 % of the grass columns ("almost all" the same size)
    rng = _component_rng(seed, "vokselia.flowers")
    free = np.ones(len(grass_x), bool)
    free[pick] = False
    fx, fz = grass_x[free], grass_z[free]
    keep = rng.uniform(size=len(fx)) < 0.01
    if len(fx) and not keep.any():
        keep[rng.integers(len(fx))] = True  # at least one, even in tiny worlds
    fx, fz = fx[keep], fz[keep]
    if len(fx):
        b.add(voxels(fx, h[fx, fz], fz, scale=0.5),
              np.repeat(np.asarray(chunk_names)[chunk(fx, fz)], 12), "flower")
    # glowing cubes (area lights), each its own mesh
    rng = _component_rng(seed, "vokselia.lamps")
    for i in range(6):
        gx_i, gz_i = rng.integers(0, columns, 2)
        b.add(voxels(np.array([gx_i]), np.array([max(h[gx_i, gz_i], water_level)]),
                     np.array([gz_i])), f"lamp_{i}", "glow")
    return b.result()


def conference(seed: int = 0, detail: float = 1.0, chairs: int = 16) -> StandIn:
    """Closed conference room 16 x 3.5 x 10 m: a long rounded table, upholstered chairs
    with chrome bases, a glass partition, eight ceiling light panels (§5: encloses the
    cameras).  Slots: floor, ceiling, wall, light, table, fabric, metal, glass."""
    chairs = _setting_int(chairs, "chairs", 0)
    b = _Builder()
    _room_shell(b, (-8.0, 0.0, -5.0), (8.0, 3.5, 5.0))
    for i, (x, z) in enumerate((x, z) for x in (-6.0, -2.0, 2.0, 6.0) for z in (-2.0, 2.0)):
        b.add(_quad((x - 0.6, 3.45, z - 0.6), (x + 0.6, 3.45, z - 0.6), (x - 0.6, 3.45, z + 0.6)),
              f"light_{i}", "light")
    n_lat, n_lon = _res(48, detail, 4), _res(96, detail, 8)
    table = _radial(_superellipsoid((4.5, 0.04, 1.1), 8.0), n_lat, n_lon)
    b.add(_place(table, offset=(0.0, 0.76, 0.0)), "table", "table")
    for i, (x, z) in enumerate((x, z) for x in (-3.8, 3.8) for z in (-0.8, 0.8)):
        b.add(_boxes([(x - 0.05, 0.0, z - 0.05)], [(x + 0.05, 0.72, z + 0.05)]), "table", "table")
    # chairs around the table
    rng = _component_rng(seed, "conference.chairs")
    c_lat, c_lon = _res(24, detail, 4), _res(48, detail, 6)
    seat = _radial(_superellipsoid((0.26, 0.05, 0.26), 4.0), c_lat, c_lon)
    back = _radial(_superellipsoid((0.25, 0.28, 0.04), 4.0), c_lat, c_lon)
    pole = _lathe(np.array([0.0, 0.42]), np.array([0.025, 0.025]), _res(16, detail, 6))
    n = int(chairs)
    per_side = max(1, (n + 1) // 2)
    xs = np.linspace(-3.9, 3.9, per_side)
    for i in range(n):
        side = 1.0 if i % 2 == 0 else -1.0
        x = xs[(i // 2) % per_side] + rng.uniform(-0.1, 0.1)
        z = side * (1.55 + rng.uniform(-0.05, 0.15))
        turn = _rotation((0, 1, 0), rng.uniform(-0.3, 0.3))
        mesh = f"chair_{i}"
        b.add(_place(seat, turn, (x, 0.47, z)), mesh, "fabric")
        b.add(_place(back, turn, (x, 0.82, z + side * 0.25)), mesh, "fabric")
        b.add(_place(pole, None, (x, 0.0, z)), mesh, "metal")
        feet = np.array([[0.3 * math.cos(a), 0.3 * math.sin(a)] for a in
                         np.linspace(0, 2 * math.pi, 5, endpoint=False)])
        lo = np.column_stack([x + np.minimum(feet[:, 0], 0) - 0.02, np.zeros(5),
                              z + np.minimum(feet[:, 1], 0) - 0.02])
        hi = np.column_stack([x + np.maximum(feet[:, 0], 0) + 0.02, np.full(5, 0.04),
                              z + np.maximum(feet[:, 1], 0) + 0.02])
        b.add(_boxes(lo, hi), mesh, "metal")
    # glass partition panels with gaps, and a wall screen
    for i, x in enumerate(np.arange(-7.0, -1.0, 1.25)):
        b.add(_boxes([(x, 0.0, 3.6)], [(x + 1.15, 2.6, 3.62)]), f"glass_{i}", "glass")
    b.add(_boxes([(7.9, 1.0, -1.5)], [(7.98, 2.6, 1.5)]), "screen", "metal")
    return b.result()


def fireplace_room(seed: int = 0, detail: float = 1.0, books: int = 120) -> StandIn:
    """Living room 8 x 3 x 6 m: a brick fireplace with flames (area light), a mirror over
    the mantel, a window (sky through a glass pane), sofa, rug, coffee table with a glass
    vase, and a bookshelf (§5: encloses the cameras).  Slots: floor, ceiling, wall, brick,
    fire, wood, mirror, fabric, rug, glass, shelf, book_a, book_b."""
    books = _setting_int(books, "books", 0)
    b = _Builder()
    _room_shell(b, (-4.0, 0.0, -3.0), (4.0, 3.0, 3.0), skip=("z-",))
    # wall z = -3 with a window opening, facing +z (inwards); glass pane in the opening
    _frame_with_hole(b, "wall_z-", "wall", -3.0, (-4.0, 4.0), (0.0, 3.0), (-3.0, -1.0),
                     (1.0, 2.4), plane="z", facing=+1)
    b.add(_boxes([(-3.0, 1.0, -3.02)], [(-1.0, 2.4, -2.99)]), "window", "glass")
    # fireplace on the x = -4 wall: pillars, lintel, back, hearth, chimney breast
    parts = [((-4.0, 0.0, -1.0), (-3.5, 1.2, -0.7)), ((-4.0, 0.0, 0.7), (-3.5, 1.2, 1.0)),
             ((-4.0, 0.9, -0.7), (-3.5, 1.2, 0.7)), ((-4.0, 0.0, -0.7), (-3.9, 0.9, 0.7)),
             ((-3.6, 0.0, -1.1), (-3.2, 0.08, 1.1)), ((-4.0, 1.2, -1.1), (-3.4, 1.3, 1.1))]
    for lo, hi in parts:
        b.add(_boxes([lo], [hi]), "fireplace", "brick")
    b.add(_boxes([(-4.0, 1.5, -0.8)], [(-3.97, 2.5, 0.8)]), "mirror", "mirror")
    rng = _component_rng(seed, "fireplace.fire")
    f_lat, f_lon = _res(24, detail, 4), _res(40, detail, 6)
    for i in range(4):
        noise = _wave_noise(rng, 10, 0.3, 4.0)
        flame = _radial(lambda d, n=noise: 0.1 * np.exp(n(d)), f_lat, f_lon)
        z = -0.45 + 0.3 * i
        b.add(_place(flame, offset=(-3.7, 0.35, z), scale=(0.8, 2.0, 0.8)), "fire", "fire")
    log = _lathe(np.array([-0.5, 0.5]), np.array([0.07, 0.07]), _res(24, detail, 6))
    for i, z in enumerate((-0.2, 0.2)):
        b.add(_place(log, _rotation((1, 0, 0), math.pi / 2), (-3.7, 0.15, z * 0.2)), "logs", "wood")
    # sofa and coffee table (rounded boxes), a rug with pile
    s_lat, s_lon = _res(32, detail, 4), _res(64, detail, 6)
    sofa = [((1.0, 0.42, 0.0), (0.45, 0.12, 1.2)), ((1.4, 0.75, 0.0), (0.12, 0.35, 1.2)),
            ((1.0, 0.55, -1.25), (0.45, 0.25, 0.1)), ((1.0, 0.55, 1.25), (0.45, 0.25, 0.1)),
            ((1.0, 0.15, 0.0), (0.45, 0.15, 1.3))]
    for i, (centre, half) in enumerate(sofa):
        b.add(_place(_radial(_superellipsoid(half, 5.0), s_lat, s_lon), offset=centre),
              "sofa", "fabric")
    table = _radial(_superellipsoid((0.5, 0.03, 0.8), 8.0), s_lat, s_lon)
    b.add(_place(table, offset=(-0.5, 0.45, 0.0)), "coffee_table", "wood")
    leg = _lathe(np.array([0.0, 0.42]), np.array([0.03, 0.03]), _res(12, detail, 6))
    for x, z in ((-0.9, -0.7), (-0.9, 0.7), (-0.1, -0.7), (-0.1, 0.7)):
        b.add(_place(leg, offset=(x, 0.0, z)), "coffee_table", "wood")
    vase_t = np.linspace(0.0, 1.0, _res(24, detail, 4))
    vase = _lathe(0.35 * vase_t, 0.05 + 0.06 * np.sin(math.pi * vase_t) ** 2, _res(32, detail, 6))
    b.add(_place(vase, offset=(-0.5, 0.48, 0.2)), "vase", "glass")
    rng = _component_rng(seed, "fireplace.rug")
    pile = _wave_noise(rng, 8, 0.004, 40.0)
    ru, rv = _res(64, detail, 2), _res(48, detail, 2)
    b.add(_grid((-1.6, 0.005, -1.6), (0.0, 0.0, 3.2), (2.6, 0.0, 0.0), ru, rv,
                lambda u, v: 0.005 + pile(np.stack([u, v, 0 * u], -1))), "rug", "rug")
    # bookshelf on the x = +4 wall with books of random sizes
    for y in (0.0, 0.5, 1.0, 1.5, 2.0):
        b.add(_boxes([(3.6, y, -2.0)], [(4.0, y + 0.03, 0.0)]), "shelf", "shelf")
    rng = _component_rng(seed, "fireplace.books")
    n_books = int(books)
    shelf = rng.integers(0, 4, n_books)
    widths = rng.uniform(0.02, 0.06, n_books)
    heights = rng.uniform(0.25, 0.45, n_books)
    depths = rng.uniform(0.18, 0.3, n_books)
    lo, hi = [], []
    cursor = np.full(4, -1.98)
    for s, w, hgt, d in zip(shelf, widths, heights, depths):
        if cursor[s] + w > -0.02:
            continue
        y = 0.03 + 0.5 * s
        lo.append((4.0 - d, y, cursor[s]))
        hi.append((4.0, y + hgt, cursor[s] + w))
        cursor[s] += w + 0.002
    lo, hi = np.array(lo).reshape(-1, 3), np.array(hi).reshape(-1, 3)
    colour = np.arange(len(lo)) % 2 == 0
    b.add(_boxes(lo[colour], hi[colour]), "books", "book_a")
    b.add(_boxes(lo[~colour], hi[~colour]), "books", "book_b")
    return b.result()


def buddha(seed: int = 0, detail: float = 1.0) -> StandIn:
    """One finely tessellated seated statue (2 m) on a pedestal and a wide ground plane,
    under the sky (§5: a highly triangulated mesh that only occupies part of the view).
    Slots: statue, stone, ground."""
    b = _Builder()
    rings, segments = _res(256, detail, 8), _res(192, detail, 8)
    # silhouette of a seated figure: crossed legs, waist, chest, shoulders, neck, head
    prof_y = [0.0, 0.10, 0.25, 0.40, 0.70, 1.00, 1.20, 1.30, 1.38, 1.45, 1.60, 1.75, 1.85,
              1.92, 1.98]
    prof_r = [0.70, 0.78, 0.80, 0.55, 0.45, 0.50, 0.55, 0.35, 0.15, 0.22, 0.26, 0.23, 0.12,
              0.09, 0.03]
    y = np.linspace(0.0, 1.98, rings)
    from scipy.interpolate import PchipInterpolator  # ~0.5 s of import: this profile only

    r = PchipInterpolator(prof_y, prof_r)(y)
    rng = _component_rng(seed, "buddha.robe")
    folds = [(rng.integers(3, 24), rng.uniform(2, 30), rng.uniform(0, 2 * math.pi),
              rng.uniform(0.005, 0.02)) for _ in range(24)]

    def shape(yy, phi):
        knees = 1.0 + 0.3 * np.exp(-((yy - 0.18) / 0.14) ** 2) * np.maximum(0, np.cos(phi)) ** 2
        oval = 1.0 - 0.18 * np.sin(phi) ** 2 * (yy > 0.3)
        robe = 1.0 + sum(a * np.sin(k * phi + f * yy + p) for k, f, p, a in folds)
        return knees * oval * robe

    statue = _lathe(y, r, segments, modulation=shape)
    b.add(_place(statue, offset=(0.0, 0.5, 0.0)), "statue", "statue")
    b.add(_lathe(np.array([0.0, 0.5]), np.array([1.1, 1.0]), 48), "pedestal", "stone")
    b.add(_quad((-100.0, 0.0, -100.0), (-100.0, 0.0, 100.0), (100.0, 0.0, -100.0)), "ground",
          "ground")
    return b.result()


def car(seed: int = 0, detail: float = 1.0) -> StandIn:
    """A finely tessellated car (painted body, glass cabin, chrome bumpers and rims, tyres)
    on a ground plane, with two mirror walls behind and beside it that bounce rays back to
    the car (§5), under the sky.  Slots: paint, glass, chrome, rubber, ground, mirror."""
    b = _Builder()
    rng = _component_rng(seed, "car.body")
    dents = _wave_noise(rng, 6, 0.01, 3.0)
    n_lat, n_lon = _res(160, detail, 6), _res(320, detail, 8)
    body = _radial(_superellipsoid((2.4, 0.42, 0.95), 3.5, lambda d: 1.0 + dents(d)), n_lat, n_lon)
    b.add(_place(body, offset=(0.0, 0.72, 0.0)), "body", "paint")
    c_lat, c_lon = _res(80, detail, 4), _res(160, detail, 8)
    cabin = _radial(_superellipsoid((1.3, 0.4, 0.8), 3.0), c_lat, c_lon)
    b.add(_place(cabin, offset=(-0.25, 1.0, 0.0)), "cabin", "glass")
    bumper = _radial(_superellipsoid((0.12, 0.1, 0.9), 4.0), _res(24, detail, 4),
                     _res(48, detail, 6))
    for i, x in enumerate((-2.42, 2.42)):
        b.add(_place(bumper, offset=(x, 0.45, 0.0)), f"bumper_{i}", "chrome")
    # wheels: a tyre (torus-like lathe profile) and a chrome rim disc, axis along z
    k, s = _res(24, detail, 6), _res(64, detail, 8)
    ty = np.linspace(-0.12, 0.12, k)
    tyre = _lathe(ty, 0.28 + 0.08 * np.sqrt(1.0 - (ty / 0.125) ** 4), s)  # rounded shoulders
    rim = _lathe(np.array([-0.125, 0.125]), np.array([0.24, 0.24]), s,
                 modulation=lambda yy, phi: 1.0 - 0.1 * (np.cos(5 * phi) > 0.7))
    axis_z = _rotation((1, 0, 0), math.pi / 2)
    for i, (x, z) in enumerate((x, z) for x in (-1.5, 1.55) for z in (-0.85, 0.85)):
        b.add(_place(tyre, axis_z, (x, 0.36, z)), f"wheel_{i}", "rubber")
        b.add(_place(rim, axis_z, (x, 0.36, z + np.sign(z) * 0.005)), f"wheel_{i}", "chrome")
    b.add(_quad((-30.0, 0.0, -30.0), (-30.0, 0.0, 30.0), (30.0, 0.0, -30.0)), "ground", "ground")
    # the two reflective planes: one behind the car facing +z, one beside it facing +x
    b.add(_quad((-6.0, 0.0, -3.5), (6.0, 0.0, -3.5), (-6.0, 4.0, -3.5)), "mirror_back", "mirror")
    b.add(_quad((-6.0, 0.0, -3.5), (-6.0, 4.0, -3.5), (-6.0, 0.0, 6.0)), "mirror_side", "mirror")
    return b.result()


#: the stand-in generators by name (the names of the paper's scenes, §5)
GENERATORS: dict[str, Callable[..., StandIn]] = {
    "sponza": sponza,
    "gallery": gallery,
    "vokselia_spawn": vokselia_spawn,
    "conference": conference,
    "fireplace_room": fireplace_room,
    "buddha": buddha,
    "car": car,
}


def generator_settings(name: str) -> dict[str, object]:
    """The settings (keyword arguments other than seed and detail) of a generator, with
    their defaults."""
    params = inspect.signature(GENERATORS[name]).parameters
    return {k: p.default for k, p in params.items() if k not in ("seed", "detail")}


def generate(name: str, seed: int = 0, detail: float = 1.0, **settings) -> StandIn:
    """Run stand-in generator ``name``; unknown names, settings or bad values raise
    ValueError naming them."""
    if name not in GENERATORS:
        raise ValueError(f"unknown generator {name!r} (known: {', '.join(GENERATORS)})")
    known = generator_settings(name)
    for key in settings:
        if key not in known:
            raise ValueError(f"generator {name!r} has no setting {key!r} "
                             f"(settings: {', '.join(known) or 'none'})")
    if isinstance(detail, bool) or not isinstance(detail, (int, float)) or \
            not math.isfinite(detail) or detail <= 0:
        raise ValueError(f"detail must be a positive number, got {detail!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return GENERATORS[name](seed=int(seed), detail=float(detail), **settings)
