"""RenderSession: build the BVH for a configuration, render frames, time both (§3.1, §3.3).

§3.3 and Figure 1: in every tuning iteration "the acceleration structure is built using the
new parameters.  After rendering, the autotuner completes its measurements".  The tuner
optimises either the rendering time (``render_time``: progressive rendering, the BVH is
built once) or "the total time, sum of rendering and acceleration structure building time"
(``total_time``: a real-time setting that rebuilds every frame).  A
:class:`Measurement` carries both times and the deterministic counters behind the third
objective ``render_cost`` (docs/ARCHITECTURE.md).

Measurement hygiene:

* ``build_s`` is the wall time of :func:`bvhtune.bvh.build.build_bvh` (Embree's
  ``rtcBuildBVH`` with the numba callbacks plus the flattening), nothing else;
* ``render_s`` is the wall time of the parallel tile kernel of one frame, nothing else
  (buffers are allocated and counters reset outside the timed region);
* Python's garbage collector is paused inside both timed regions
  (:mod:`bvhtune.bvh.gc_pause`): a collection the harness's allocations bring on runs after
  them, untimed;
* JIT compilation is kept out: the constructor builds the scene's BVH once and renders a
  tiny frame, which compiles (or loads from numba's cache) every kernel with the argument
  types the measurements will use.  Should a timed call compile anyway (a new argument
  type), the timing is discarded and repeated;
* every repeat is kept (``build_repeats``, ``render_repeats``); the reported values are
  their medians.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field

import numba
import numpy as np
from numba.core import event as numba_event

from bvhtune.bvh.blas_threads import limit_blas_threads
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import PARAMETERS, RECOMMENDED, BuildConfig
from bvhtune.bvh.gc_pause import timed
from bvhtune.scene.cameras import Camera

from ._kernel_cache import compile_in_turns, turn_lock_prefix
from .camera import camera_frame
from .film import Film
from .integrator import (
    COUNTER_ALPHA_SKIPPED,
    COUNTER_ALPHA_TESTS,
    COUNTER_NODE_VISITS,
    COUNTER_RAYS,
    COUNTER_TRIANGLE_TESTS,
    MODES,
    N_COUNTERS,
    _render_tiles,
    rays_per_path,
    render_frame,
    tile_count,
)
from .lights import build_light_table
from .materials import pack_materials
from .textures import pack_textures, scene_alpha_mask

__all__ = ["RenderSession", "Measurement", "FrameResult", "ProgressiveResult"]

#: the image size of the warm-up render (small: it only has to compile the kernels)
_WARMUP_SIZE = 8
#: warm-up builds: one per builder code path, on the first triangles of the scene
_WARMUP_TRIANGLES = 64
_WARMUP_CONFIGS = (BuildConfig(quality=1, branchingFactor=8),
                   BuildConfig(quality=3, branchingFactor=4, static=True),
                   BuildConfig(compact=True, robust=True, maxLeafSize=4))


def compile_seconds(events) -> float:
    """Wall seconds inside the outermost ``numba:compile`` events of a recorder's buffer
    (``(timestamp, Event)`` pairs): a kernel compiling its callees is counted once.  A kernel
    loaded from numba's cache broadcasts no such event."""
    depth, start, total = 0, 0.0, 0.0
    for timestamp, event in events:
        if event.is_start:
            if depth == 0:
                start = timestamp
            depth += 1
        elif event.is_end and depth > 0:
            depth -= 1
            if depth == 0:
                total += timestamp - start
    return total


@dataclass(frozen=True)
class Measurement:
    """One tuning measurement (docs/ARCHITECTURE.md): medians, raw repeats, counters."""

    build_s: float
    render_s: float
    build_repeats: list
    render_repeats: list
    node_visits: int
    triangle_tests: int
    rays: int
    #: alpha tests and cut-away hits of the traversal (0 in scenes without cut-outs)
    alpha_tests: int = 0
    alpha_skipped: int = 0


@dataclass(frozen=True)
class FrameResult:
    """One rendered frame of a progressive render."""

    frame: int
    render_s: float
    node_visits: int
    triangle_tests: int
    rays: int
    alpha_tests: int = 0
    alpha_skipped: int = 0


@dataclass
class ProgressiveResult:
    """A progressive render: the mean image over ``spp`` frames and every frame's result."""

    image: np.ndarray                  # float64 (H, W, 3) pixel-wise mean over the frames
    build_s: float
    frames: list = field(default_factory=list)
    #: pixel-wise sample variance of the frames (None for a single frame); the variance of
    #: ``image`` is this divided by the number of frames
    variance: np.ndarray | None = None

    @property
    def render_s(self) -> list:
        return [f.render_s for f in self.frames]

    @property
    def node_visits(self) -> int:
        return sum(f.node_visits for f in self.frames)

    @property
    def triangle_tests(self) -> int:
        return sum(f.triangle_tests for f in self.frames)

    @property
    def rays(self) -> int:
        return sum(f.rays for f in self.frames)

    @property
    def alpha_tests(self) -> int:
        return sum(f.alpha_tests for f in self.frames)

    @property
    def alpha_skipped(self) -> int:
        return sum(f.alpha_skipped for f in self.frames)


def _positive_int(name, value, minimum=1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


class RenderSession:
    """Renders one scene at a fixed image size, for any BVH configuration and camera.

    Parameters
    ----------
    scene : bvhtune.scene.model.Scene
    width, height : image size (the tuner uses 128 x 128, one sample per pixel)
    max_bounces : path length limit (§3.1: three bounces)
    seed : random seed; with (pixel, frame) it determines every random number
    threads : worker threads for building and rendering (``None``: numba's default, all
        cores)
    mode : ``"mis"`` (§3.1), ``"light"`` (light sampling only) or ``"bsdf"`` (BSDF sampling
        only); the latter two exist for the tests
    widths : the branching factors the session will render, or ``None`` (default): every
        one, as a measuring session needs.  The warm-up has these ready before it returns;
        the other widths' kernels it compiles only while no other process is compiling
        them, and leaves them otherwise (a fresh install's first jobs, the previews, so
        share the compilation instead of waiting for each other).  A width left out is
        compiled or loaded at its first frame, whose timing is then taken again.
    """

    def __init__(self, scene, width: int = 128, height: int = 128, max_bounces: int = 3,
                 seed: int = 0, threads: int | None = None, mode: str = "mis",
                 widths=None):
        self.scene = scene
        self.width = _positive_int("width", width)
        self.height = _positive_int("height", height)
        self.max_bounces = _positive_int("max_bounces", max_bounces, minimum=0)
        self.seed = _positive_int("seed", seed, minimum=0)
        if threads is not None:
            threads = _positive_int("threads", threads)
            if threads > numba.config.NUMBA_NUM_THREADS:
                raise ValueError(f"threads must be at most {numba.config.NUMBA_NUM_THREADS} "
                                 f"(numba's thread pool), got {threads}")
        self.threads = threads
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        self.mode = mode
        self._mode_code = MODES[mode]
        if widths is not None:
            try:
                widths = frozenset(widths)
            except TypeError:
                raise ValueError(f"widths must be a collection of branching factors, got "
                                 f"{widths!r}") from None
            choices = next(spec.choices for spec in PARAMETERS
                           if spec.name == "branchingFactor")
            if not widths or not widths <= set(choices):
                raise ValueError(f"widths must be branching factors among {sorted(choices)}, "
                                 f"got {sorted(widths)}")
        self._widths = widths
        self.textures, colour_maps, cut_outs = pack_textures(scene.materials)
        self.materials = pack_materials(scene.materials, colour_maps)
        #: the traversal's cut-out masks, None when no triangle is cut out
        self.alpha = scene_alpha_mask(scene, self.textures, cut_outs)
        self.uvs = None if scene.uvs is None else np.ascontiguousarray(scene.uvs, np.float32)
        self.lights = build_light_table(scene.vertices, scene.triangles, scene.triangle_material,
                                        self.materials, scene.environment)
        self.triangle_material = np.ascontiguousarray(scene.triangle_material, dtype=np.int32)
        self.scene_scale = float(scene.diagonal)
        self._image = np.zeros((self.height, self.width, 3), np.float64)
        self._camera_frames: dict[int, tuple[Camera, np.ndarray]] = {}
        self._tile_counters = np.zeros((tile_count(self.width, self.height), N_COUNTERS),
                                       np.int64)
        #: the image of the last frame rendered by :meth:`measure` (float64 (H, W, 3))
        self.last_image = None
        self.last_alpha = (0, 0)
        # idle BLAS workers spin on the cores a build is timed on (bvhtune.bvh.blas_threads)
        limit_blas_threads()
        # the warm-up compiles what numba's cache does not hold yet: a cost paid once per
        # install, by whichever job runs first, which the run-time estimate must not count
        # per job (bvhtune.plots.estimate)
        with numba_event.install_recorder("numba:compile") as compiled:
            self._warm_up()
        #: seconds the warm-up spent compiling kernels (0 when numba's cache held them all)
        self.compile_s = compile_seconds(compiled.buffer)

    # ----------------------------------------------------------------- internals
    def _use_threads(self) -> None:
        numba.set_num_threads(self.threads or numba.config.NUMBA_NUM_THREADS)

    def _warm_up(self) -> None:
        """Compile (or load) every kernel with the argument types of the measurements."""
        self._use_threads()
        # the builder's code paths (Morton, binned SAH, spatial splits; the leaf layouts)
        # on a slice of the scene's own arrays, so the argument types are the real ones
        few = self.scene.triangles[:_WARMUP_TRIANGLES]
        trees = [build_bvh(self.scene.vertices, few, config, threads=self.threads)
                 for config in _WARMUP_CONFIGS]
        trees.append(build_bvh(self.scene.vertices, self.scene.triangles, RECOMMENDED,
                               threads=self.threads))
        size = _WARMUP_SIZE
        cam = np.array([0, 0, 0, 0, 0, -1, 1, 0, 0, 0, 1, 0], np.float64)
        image = np.zeros((size, size, 3), np.float64)
        counters = np.zeros((tile_count(size, size), N_COUNTERS), np.int64)
        n = size * size * rays_per_path(self.max_bounces)
        record = (np.empty((n, 8), np.float64), np.empty(n, np.int8))
        # the traversal is specialised per branching factor (the node records carry the
        # width), so every width is rendered once here, not compiled inside a timed frame;
        # the ray-recording variant (the benchmark's) once, with the scene's own tree.  Each
        # specialisation under its own lock, so that processes warming up together in a
        # fresh install compile different widths side by side (_kernel_cache).
        def frame_task(bvh, rec):
            return lambda: render_frame(
                bvh, self.materials, self.lights, self.triangle_material, cam, size, size,
                seed=self.seed, frame=0, max_bounces=self.max_bounces, mode=self._mode_code,
                scene_scale=self.scene_scale, image=image, tile_counters=counters, record=rec,
                **self._texture_arguments())
        cut_outs = "plain" if self.alpha is None else "masked"
        tasks = [(bvh.width, f"w{bvh.width}-{cut_outs}", frame_task(bvh, rec))
                 for bvh, rec in [(tree, None) for tree in trees] + [(trees[-1], record)]]
        # the widths this session needs first, then the others, which another process may
        # already be compiling (compile_in_turns drops those instead of waiting)
        needed = [(key, task) for w, key, task in tasks if self._needs(w)]
        optional = [(key, task) for w, key, task in tasks if not self._needs(w)]
        compile_in_turns(needed + optional, turn_lock_prefix(_render_tiles),
                         optional={key for key, _ in optional})

    def _needs(self, width: int) -> bool:
        return self._widths is None or width in self._widths

    def _texture_arguments(self) -> dict:
        return {"textures": self.textures, "uvs": self.uvs, "alpha": self.alpha}

    def _camera(self, camera) -> np.ndarray:
        # A Camera is immutable, so its frame is computed once per session: a search renders
        # one camera 40 times, and camera_frame's small numpy calls cost about 0.2 ms each
        if not isinstance(camera, Camera):
            return camera_frame(camera, self.width, self.height)
        cached = self._camera_frames.get(id(camera))
        if cached is None:  # the entry keeps the camera alive, so its id is not reused
            cached = self._camera_frames[id(camera)] = (camera, camera_frame(
                camera, self.width, self.height))
        return cached[1]

    def build(self, config: BuildConfig):
        """Build the BVH for ``config``; returns ``(bvh, seconds)``.

        Raises :class:`~bvhtune.bvh.errors.EmbreeBuildError` when Embree cannot build it.
        """
        if not isinstance(config, BuildConfig):
            raise ValueError(f"config must be a BuildConfig, got {type(config).__name__}")
        self._use_threads()
        # wall time, the garbage collector paused (bvh.gc_pause)
        bvh, (seconds,) = timed(lambda: build_bvh(self.scene.vertices, self.scene.triangles,
                                                  config, threads=self.threads))
        return bvh, seconds

    def render(self, bvh, camera, frame: int = 0, record=None):
        """Render frame ``frame`` from ``camera`` with a built BVH.

        Returns ``(seconds, (node_visits, triangle_tests, rays))``; the image is in
        :attr:`last_image` and the alpha counters of the frame in :attr:`last_alpha`
        ``(alpha tests, skipped hits)``.  ``record`` is passed to
        :func:`~bvhtune.render.integrator.render_frame` (the benchmark's ray recording).
        """
        frame = _positive_int("frame", frame, minimum=0)
        cam = self._camera(camera)
        self._use_threads()
        image, tiles = self._image, self._tile_counters
        for _attempt in range(2):
            # the overloads' count, not .signatures (a list of every signature rebuilt per
            # call: 0.2 ms a frame)
            compiled = len(_render_tiles.overloads)
            seconds = render_frame(bvh, self.materials, self.lights, self.triangle_material,
                                   cam, self.width, self.height, seed=self.seed,
                                   frame=frame, max_bounces=self.max_bounces,
                                   mode=self._mode_code, scene_scale=self.scene_scale,
                                   image=image, tile_counters=tiles, record=record,
                                   **self._texture_arguments())
            if len(_render_tiles.overloads) == compiled:
                break  # nothing was compiled or loaded inside the timed call
        totals = tiles.sum(axis=0)
        self.last_image = image.copy()
        self.last_alpha = (int(totals[COUNTER_ALPHA_TESTS]), int(totals[COUNTER_ALPHA_SKIPPED]))
        return seconds, (int(totals[COUNTER_NODE_VISITS]), int(totals[COUNTER_TRIANGLE_TESTS]),
                         int(totals[COUNTER_RAYS]))

    # ----------------------------------------------------------------- public API
    def measure(self, config: BuildConfig, camera, frame: int = 0, repeats: int = 1
                ) -> Measurement:
        """Build the BVH for ``config`` and render frame ``frame`` from ``camera``,
        ``repeats`` times each; medians, raw repeats and the counters of the frame.

        Raises :class:`~bvhtune.bvh.errors.EmbreeBuildError` when the configuration cannot
        be built (the tuner records it as infeasible).
        """
        repeats = _positive_int("repeats", repeats)
        self._camera(camera)   # a bad camera fails before any build
        build_times, render_times = [], []
        bvh = None
        for _ in range(repeats):
            bvh, seconds = self.build(config)
            build_times.append(seconds)
        counters = None
        for _ in range(repeats):
            seconds, c = self.render(bvh, camera, frame)
            render_times.append(seconds)
            if counters is not None and c != counters:
                raise RuntimeError(f"counters changed between repeats ({counters} -> {c}): "
                                   f"the renderer is not deterministic")
            counters = c
        return Measurement(
            build_s=float(statistics.median(build_times)),
            render_s=float(statistics.median(render_times)),
            build_repeats=build_times,
            render_repeats=render_times,
            node_visits=counters[0],
            triangle_tests=counters[1],
            rays=counters[2],
            alpha_tests=self.last_alpha[0],
            alpha_skipped=self.last_alpha[1],
        )

    def render_progressive(self, config: BuildConfig, camera, spp: int,
                           first_frame: int = 0) -> ProgressiveResult:
        """Build once, then render ``spp`` frames (one sample per pixel each, frames
        ``first_frame .. first_frame + spp - 1``) and return their pixel-wise mean."""
        spp = _positive_int("spp", spp)
        self._camera(camera)
        bvh, build_s = self.build(config)
        film = Film(self.width, self.height)
        frames = []
        for k in range(spp):
            frame = first_frame + k
            seconds, (nodes, tests, rays) = self.render(bvh, camera, frame)
            film.add(self._image)
            frames.append(FrameResult(frame, seconds, nodes, tests, rays, *self.last_alpha))
        return ProgressiveResult(image=film.mean(), build_s=build_s, frames=frames,
                                 variance=film.variance() if spp > 1 else None)
