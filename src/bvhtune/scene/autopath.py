"""Camera paths generated from the geometry (``cameras: auto`` in a scene file).

§5.2.1 moves the cameras "through the scenes ... interpolating the movement using a simple
spline" through hand-placed control points. Placing them by hand inside a real interior is
trial and error, so a scene file may ask for them to be generated instead::

    cameras: auto                       # walk if the box's centre is inside an enclosure, else orbit
    cameras: {kind: walk, n: 6, margin: 0.3}
    cameras: {kind: orbit, n: 8}

* **orbit**: ``n`` control points on a ring around the bounding box's centre, one diagonal
  away and a quarter of the box's height above the centre, all looking at the centre.
* **walk**: a path inside the enclosure that keeps at least ``margin`` (default 5% of the
  bounding-box diagonal) from every triangle and looks along itself. Candidates lie on a grid
  at eye height (15, 30 and 50% of the box's height); a candidate is *inside* when rays from
  it hit geometry in at least ``enclosed_fraction`` of 64 directions (an interior with a roof
  opening or windows still counts) and meet mostly front faces (from inside a closed solid,
  such as a scanned statue, at least 90% of first hits are back faces). ``n`` waypoints are chosen farthest-first from the
  candidate with the most room (candidates with two margins of room preferred), ordered as a
  nearest-neighbour tour through straight segments that keep the margin, and joined by
  control points about one margin apart, each looking at the next (so the spline follows the
  checked segments at an even speed). The interpolated path is then sampled until samples
  are at most a quarter margin apart, and every sample must keep 1.2 margins: since the
  distance to the geometry changes no faster than the camera moves, every camera on the path
  keeps the margin. Where a sample does not, the waypoint nearest to it is dropped and the
  path rebuilt.

Distances to the geometry are exact point-to-triangle distances (not ray samples), so "at
least ``margin`` from every triangle" is measured, not sampled by rays; rays (Embree's own
kernels through embreex) decide only which candidates are inside.
Everything is deterministic: no random choice is made.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from bvhtune.scene.cameras import Camera, camera_path, looks_along_up

__all__ = ["AutoPathError", "PATH_KINDS", "auto_camera_points", "distance_to_triangles"]

PATH_KINDS = ("orbit", "walk")

#: directions of the inside test (a Fibonacci sphere)
_INSIDE_RAYS = 64
#: a point whose rays meet back faces first this often is inside a closed solid
_SOLID_BACK_FRACTION = 0.9


class AutoPathError(ValueError):
    """No path with the asked-for properties exists in this geometry; the message says why."""


def _fibonacci_directions(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), z, r * np.sin(phi)], axis=1)


def _closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Closest points of triangles (a, b, c) (each (T,3)) to the point p (3,), by the regions
    of the triangle (Ericson, Real-Time Collision Detection, §5.1.5), vectorised."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v_face, w_face = vb / denom, vc / denom
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    out = a + ab * v_face[:, None] + ac * w_face[:, None]  # inside the face
    # edge and vertex regions, in the reverse order of precedence so the first rule wins
    edge_bc = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
    out = np.where(edge_bc[:, None], b + (c - b) * t_bc[:, None], out)
    edge_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    out = np.where(edge_ac[:, None], a + ac * t_ac[:, None], out)
    at_c = (d6 >= 0) & (d5 <= d6)
    out = np.where(at_c[:, None], c, out)
    edge_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    out = np.where(edge_ab[:, None], a + ab * t_ab[:, None], out)
    at_b = (d3 >= 0) & (d4 <= d3)
    out = np.where(at_b[:, None], b, out)
    at_a = (d1 <= 0) & (d2 <= 0)
    out = np.where(at_a[:, None], a, out)
    return out


class _Distances:
    """Exact distance from points to a triangle set, with a KD-tree over the centroids of the
    small triangles (the few large ones, e.g. a floor, are always tested)."""

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray):
        tri = np.asarray(vertices, dtype=np.float64)[np.asarray(triangles)]
        self.a, self.b, self.c = tri[:, 0], tri[:, 1], tri[:, 2]
        centroids = tri.mean(axis=1)
        radius = np.linalg.norm(tri - centroids[:, None, :], axis=2).max(axis=1)
        limit = float(np.quantile(radius, 0.99)) if len(radius) > 100 else float(radius.max())
        self.large = np.flatnonzero(radius > limit)
        self.small = np.flatnonzero(radius <= limit)
        self.small_radius = limit
        self.tree = cKDTree(centroids[self.small]) if len(self.small) else None

    def within(self, p: np.ndarray, distance: float) -> float:
        """The distance from ``p`` to the nearest triangle if it is below ``distance``,
        else ``inf`` (only triangles that can be that close are tested)."""
        candidates = self.large
        if self.tree is not None:
            near = self.tree.query_ball_point(p, distance + self.small_radius)
            candidates = np.concatenate([candidates, self.small[np.asarray(near, dtype=np.int64)]])
        if len(candidates) == 0:
            return math.inf
        closest = _closest_on_triangles(p, self.a[candidates], self.b[candidates], self.c[candidates])
        nearest = float(np.min(np.linalg.norm(closest - p, axis=1)))
        return nearest if nearest < distance else math.inf


def distance_to_triangles(points, vertices, triangles) -> np.ndarray:
    """Exact distance from each point (N,3) to the nearest triangle (brute force)."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(triangles)]
    out = np.empty(len(points))
    for i, p in enumerate(np.asarray(points, dtype=np.float64)):
        closest = _closest_on_triangles(p, tri[:, 0], tri[:, 1], tri[:, 2])
        out[i] = np.min(np.linalg.norm(closest - p, axis=1))
    return out


def _embree_scene(vertices: np.ndarray, triangles: np.ndarray):
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, np.asarray(vertices, dtype=np.float32)[np.asarray(triangles)])
    return scene


def _hits(scene, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest-hit distance of each ray (inf on a miss), through embreex, and whether the
    hit triangle faces away from the ray (its winding normal points along the ray)."""
    result = scene.run(origins.astype(np.float32), directions.astype(np.float32), output=1)
    hit = np.asarray(result["geomID"]) >= 0
    t = np.where(hit, np.asarray(result["tfar"], dtype=np.float64), np.inf)
    normals = np.asarray(result["Ng"], dtype=np.float64).reshape(-1, 3)
    back = hit & (np.einsum("ij,ij->i", normals, directions) > 0)
    return t, back


def _inside(scene, points: np.ndarray, enclosed_fraction: float) -> np.ndarray:
    """Points inside an enclosure: rays in most directions hit, and mostly front faces
    (from inside a closed solid, such as the bunny, every ray meets a back face first)."""
    directions = _fibonacci_directions(_INSIDE_RAYS)
    t, back = _hits(scene, np.repeat(points, len(directions), axis=0),
                    np.tile(directions, (len(points), 1)))
    hit = np.isfinite(t).reshape(len(points), -1)
    back = back.reshape(len(points), -1)
    return (hit.mean(axis=1) >= enclosed_fraction) & (back.mean(axis=1) < _SOLID_BACK_FRACTION)


def _orbit(lo: np.ndarray, hi: np.ndarray, n: int, fov: float) -> list[Camera]:
    centre = 0.5 * (lo + hi)
    diagonal = max(float(np.linalg.norm(hi - lo)), 1e-6)
    lift = 0.25 * max(float(hi[1] - lo[1]), 1e-3 * diagonal)
    points = []
    for angle in np.linspace(0.0, 2.0 * math.pi, n, endpoint=False):
        offset = np.array([diagonal * math.sin(angle), lift, diagonal * math.cos(angle)])
        points.append(Camera(centre + offset, centre, fov))
    return points


def _walk(vertices, triangles, lo, hi, n, margin, fov, enclosed_fraction) -> list[Camera]:
    extent = hi - lo
    scene = _embree_scene(vertices, triangles)
    distances = _Distances(vertices, triangles)
    # Candidates on a grid at eye height, away from the box's faces
    per_axis = 16
    xs = np.linspace(lo[0], hi[0], per_axis + 2)[1:-1]
    zs = np.linspace(lo[2], hi[2], per_axis + 2)[1:-1]
    ys = lo[1] + extent[1] * np.array([0.15, 0.3, 0.5])
    grid = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = _inside(scene, grid, enclosed_fraction)
    # Room around each inside candidate: exact distance, capped at 4 margins
    room = np.array([min(distances.within(p, 4 * margin), 4 * margin) if ok else 0.0
                     for p, ok in zip(grid, inside)])
    usable = np.flatnonzero(room >= _SLACK * margin)
    if len(usable) < 2:
        raise AutoPathError(
            f"no walk: only {len(usable)} of {len(grid)} eye-height points lie inside the "
            f"geometry (rays hit in at least {enclosed_fraction:.0%} of directions) with "
            f"{margin:g} of room; use a smaller margin or kind: orbit")
    candidates, room = grid[usable], room[usable]

    def clear(points: np.ndarray) -> bool:
        """Every point keeps the margin plus the sampling slack and lies in the box."""
        return all(np.all(q >= lo) and np.all(q <= hi) and
                   distances.within(q, _SLACK * margin) == math.inf for q in points)

    def segment_ok(p: np.ndarray, q: np.ndarray) -> bool:
        steps = max(int(math.ceil(float(np.linalg.norm(q - p)) / (_STEP * margin))), 1)
        return clear(p + np.linspace(0.0, 1.0, steps + 1)[:, None] * (q - p))

    # Waypoints: farthest-first from the roomiest point, preferring roomy candidates
    roomy = np.flatnonzero(room >= 2 * margin)
    pool = roomy if len(roomy) >= n else np.arange(len(candidates))
    chosen = [int(pool[np.argmax(room[pool])])]
    gap = np.linalg.norm(candidates[pool] - candidates[chosen[0]], axis=1)
    while len(chosen) < min(n, len(pool)):
        pick = int(pool[np.argmax(gap)])
        chosen.append(pick)
        gap = np.minimum(gap, np.linalg.norm(candidates[pool] - candidates[pick], axis=1))
    waypoints = [candidates[i] for i in chosen]
    while len(waypoints) >= 2:
        tour = _tour(waypoints, segment_ok)
        if len(tour) >= 2:
            controls = _densify(tour, margin)
            bad = _first_violation(_with_targets(controls, fov), clear, margin)
            if bad is None:
                return _with_targets(controls, fov)
            # drop the waypoint nearest to where the spline came too close, and rebuild
            nearest = int(np.argmin([np.linalg.norm(bad - w) for w in tour]))
            waypoints = [w for w in waypoints if w is not tour[nearest]]
        else:
            waypoints = waypoints[1:]
    raise AutoPathError(f"no walk between two points keeps {margin:g} from every triangle; "
                        f"use a smaller margin or kind: orbit")


#: samples keep the margin times this, so the path between samples keeps the margin itself
_SLACK = 1.2
#: the longest step between samples, in margins (well below 2 x (_SLACK - 1))
_STEP = 0.25


def _densify(tour: list[np.ndarray], margin: float) -> list[np.ndarray]:
    """Control points along the tour's segments, about a margin apart, so that the spline
    stays close to the checked straight segments and moves at an even speed."""
    points = [tour[0]]
    for p, q in zip(tour[:-1], tour[1:]):
        steps = max(int(math.ceil(float(np.linalg.norm(q - p)) / margin)), 1)
        points += [p + t * (q - p) for t in np.linspace(0.0, 1.0, steps + 1)[1:]]
    return points


def _first_violation(cameras: list[Camera], clear, margin: float):
    """A position on the interpolated path that breaks the margin, or None. The spline is
    sampled until consecutive samples are at most ``_STEP`` margins apart; every sample
    keeps ``_SLACK`` margins, and the distance to the geometry changes by at most the arc
    length, so every camera on the path keeps the margin (the chord between two samples
    stands in for the arc, which dense sampling makes equal to well within the slack)."""
    count = 4 * len(cameras)
    while True:
        positions = np.array([c.position for c in camera_path(cameras, count)])
        if np.max(np.linalg.norm(np.diff(positions, axis=0), axis=1)) <= _STEP * margin \
                or count > 200_000:
            break
        count *= 2
    for q in positions:
        if not clear(q[None, :]):
            return q
    return None


def _tour(points: list[np.ndarray], segment_ok) -> list[np.ndarray]:
    """Order points as a path: nearest neighbour from the first, through segments that keep
    the margin (points no such segment reaches are left out)."""
    path, rest = [points[0]], list(points[1:])
    while rest:
        reachable = [i for i, q in enumerate(rest) if segment_ok(path[-1], q)]
        if not reachable:
            break
        nearest = min(reachable, key=lambda i: float(np.linalg.norm(rest[i] - path[-1])))
        path.append(rest.pop(nearest))
    return path


def _with_targets(points: list[np.ndarray], fov: float) -> list[Camera]:
    """Cameras at ``points``, each looking at the next (the last continues the last step);
    the target is kept level where looking at the next point would look along up."""
    cameras = []
    for i, p in enumerate(points):
        step = points[i + 1] - p if i + 1 < len(points) else p - points[i - 1]
        target = p + step
        if looks_along_up(p, target):
            target = p + np.array([1.0, 0.0, 0.0]) * max(float(np.linalg.norm(step)), 1e-6)
        cameras.append(Camera(p, target, fov))
    return cameras


def auto_camera_points(vertices, triangles, kind: str | None = None, n: int = 6,
                       margin: float | None = None, vertical_fov: float = 60.0,
                       enclosed_fraction: float = 0.75) -> list[Camera]:
    """Control points of a camera path generated from the geometry (see the module doc).

    ``kind`` None chooses walk when the geometry encloses the middle of its bounding box
    (rays from there hit in at least ``enclosed_fraction`` of directions), else orbit.
    ``margin`` None is 5% of the bounding-box diagonal.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    if kind is not None and kind not in PATH_KINDS:
        raise ValueError(f"kind must be one of {', '.join(PATH_KINDS)}, got {kind!r}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n (control points) must be an integer >= 2, got {n!r}")
    if not 0.0 < enclosed_fraction <= 1.0:
        raise ValueError(f"enclosed_fraction must lie in (0, 1], got {enclosed_fraction!r}")
    used = vertices[np.unique(triangles)]
    lo, hi = used.min(axis=0), used.max(axis=0)
    diagonal = max(float(np.linalg.norm(hi - lo)), 1e-6)
    margin = 0.05 * diagonal if margin is None else float(margin)
    if not (math.isfinite(margin) and margin > 0):
        raise ValueError(f"margin must be a positive number, got {margin!r}")
    if kind is None:
        centre = 0.5 * (lo + hi)
        enclosed = _inside(_embree_scene(vertices, triangles), centre[None, :], enclosed_fraction)
        kind = "walk" if enclosed[0] else "orbit"
    if kind == "orbit":
        return _orbit(lo, hi, int(n), vertical_fov)
    return _walk(vertices, triangles, lo, hi, int(n), margin, vertical_fov, enclosed_fraction)
