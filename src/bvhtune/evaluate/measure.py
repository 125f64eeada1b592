"""Measuring predicted configurations on validation cameras (§5.2.1).

"For the verification phase we evaluate the predictor on the 20 remaining cameras.  We
compare the performance of the configuration returned by the predictor with the baseline
data."  A prediction is measured exactly like a baseline iteration — build the BVH, render
one frame at one sample per pixel — with the *same* measurement settings as the traces, and
through the tuning stage's measurement cache (:class:`bvhtune.tune.store.MeasurementStore`),
so a configuration is never measured twice for a camera, by the baselines, by this stage or
by an earlier evaluation run.

:class:`CachedRenderMeasure` is the default ``measure`` of
:func:`bvhtune.evaluate.protocol.run_protocol`; the protocol itself first looks the
configuration up in the traces, so only configurations no search tried on that camera get
here.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.tune.store import (MEASURING_LIBRARIES, MeasurementSettings, MeasurementStore,
                                TraceFileError, measuring_code_digest, read_trace)

__all__ = ["CachedRenderMeasure", "trace_settings"]


def trace_settings(paths: Iterable[str | os.PathLike]) -> dict[str, MeasurementSettings]:
    """The measurement settings of every scene's traces (``run.settings``), checked equal.

    Predictions must be measured like the baseline, so traces of one scene measured with
    different settings are an error naming the two files, and so is a trace measured by
    other code than this installation's (its settings' ``code``,
    :func:`~bvhtune.tune.store.measuring_code_digest`): its times and the new measurements
    would not be comparable.
    """
    current = measuring_code_digest()
    settings: dict[str, MeasurementSettings] = {}
    first: dict[str, Path] = {}
    for path in paths:
        document = read_trace(path)
        scene = str(document["scene"])
        these = MeasurementSettings.from_dict(document["run"]["settings"])
        if these.code is not None and these.code != current:
            raise TraceFileError(
                f"{path}: measured by other code (measuring code {these.code}; this "
                f"installation's is {current}: bvhtune.bvh, bvhtune.render or "
                f"{', '.join(MEASURING_LIBRARIES)} changed since); measure the traces again "
                f"(rerun the tune stage) before measuring against them"
            )
        if scene not in settings:
            settings[scene], first[scene] = these, Path(path)
        elif these != settings[scene]:
            raise ValueError(
                f"traces of scene {scene!r} were measured with different settings: "
                f"{first[scene]} has {settings[scene]}, {path} has {these}"
            )
    return settings


class CachedRenderMeasure:
    """``measure(scene, camera, config)``: the measurement cache, else a RenderSession.

    Parameters
    ----------
    scene_paths, camera_paths : mapping scene name -> path
        The scene file and camera table each scene's traces were made from.  They are only
        opened when a measurement is really needed.
    settings : mapping scene name -> MeasurementSettings
        As in the traces (:func:`trace_settings`).
    cache_dir : path or None
        The measurement cache directory (``None``: in memory only).
    session_factory : callable (scene, settings) -> object with ``measure`` or None
        Defaults to :class:`~bvhtune.render.session.RenderSession` with the settings' image
        size, bounces, seed and threads (its constructor warms up the JIT, untimed).

    Returns the cached measurement fields (a dict); raises
    :class:`~bvhtune.bvh.errors.EmbreeBuildError` for a configuration that cannot be built
    (also when that was cached).
    """

    def __init__(self, scene_paths: Mapping[str, str | os.PathLike],
                 camera_paths: Mapping[str, str | os.PathLike],
                 settings: Mapping[str, MeasurementSettings],
                 cache_dir: str | os.PathLike | None = None, writer: str = "evaluate",
                 session_factory: Callable[[Any, MeasurementSettings], Any] | None = None):
        self.scene_paths = dict(scene_paths)
        self.camera_paths = dict(camera_paths)
        self.settings = dict(settings)
        self.store = MeasurementStore(cache_dir, writer=writer)
        self.session_factory = session_factory
        self._sessions: dict[str, Any] = {}
        self._cameras: dict[str, list] = {}
        self.n_rendered = 0
        self.n_cached = 0

    def _session(self, scene_name: str):
        if scene_name not in self._sessions:
            from bvhtune.scene import load_scene, read_cameras

            for what, paths in (("scene file", self.scene_paths), ("camera table", self.camera_paths)):
                if scene_name not in paths:
                    raise ValueError(
                        f"a prediction for scene {scene_name!r} must be measured, but no {what} "
                        f"was given for it"
                    )
            settings = self.settings[scene_name]
            scene = load_scene(self.scene_paths[scene_name], detail=settings.detail)
            if scene.name != scene_name:
                raise ValueError(
                    f"{self.scene_paths[scene_name]} holds scene {scene.name!r}, but the traces "
                    f"are of scene {scene_name!r}"
                )
            session = (self.session_factory(scene, settings) if self.session_factory is not None
                       else settings.session(scene))
            self._cameras[scene_name] = read_cameras(self.camera_paths[scene_name])
            self._sessions[scene_name] = session
        return self._sessions[scene_name], self._cameras[scene_name]

    def __call__(self, scene: str, camera: int, config: BuildConfig) -> dict[str, Any]:
        if scene not in self.settings:
            raise ValueError(f"no measurement settings for scene {scene!r} (not in the traces)")
        settings = self.settings[scene]
        cached = self.store.get(scene, camera, config, settings)
        if cached is None:
            session, cameras = self._session(scene)
            if not 0 <= int(camera) < len(cameras):
                raise ValueError(f"camera {camera} is not in {self.camera_paths[scene]}")
            try:
                m = session.measure(config, cameras[int(camera)], frame=settings.frame,
                                    repeats=settings.repeats)
            except EmbreeBuildError as exc:
                cached = self.store.put(scene, camera, config, settings,
                                        error=str(exc) or type(exc).__name__)
            else:
                cached = self.store.put(scene, camera, config, settings, measurement=m)
            self.n_rendered += 1
        else:
            self.n_cached += 1
        if not cached.feasible:
            raise EmbreeBuildError(cached.error or "cached as infeasible", config=config)
        return dict(cached.measurement)

    def close(self) -> None:
        self.store.close()
