"""Scenes, camera paths and the 17 indicators (paper §3.2, Table 2, §4.2, §5, §5.2.1).

* :func:`load_scene` reads a scene file (``scenes/*.yaml``: mesh files or a procedural
  stand-in, materials, lights, environment, camera control points) or a bare mesh file.
* :mod:`bvhtune.scene.model`: :class:`Scene`, :class:`Material`, :class:`Environment`.
* :mod:`bvhtune.scene.standins`: the seven stand-ins for the paper's scenes (§5).
* :mod:`bvhtune.scene.cameras`: :class:`Camera`, the Catmull–Rom camera path, CSV tables.
* :mod:`bvhtune.scene.indicators`: the 17 Table 2 indicators and their §4.2 normalisation.
"""

from bvhtune.lazy import lazy_exports

#: each public name and the module that defines it, imported on first use (bvhtune.lazy)
_EXPORTS = {
    "load_scene": "bvhtune.scene.loader",
    "SceneFileError": "bvhtune.scene.loader",
    "SceneWarning": "bvhtune.scene.loader",
    "Scene": "bvhtune.scene.model",
    "Material": "bvhtune.scene.model",
    "Environment": "bvhtune.scene.model",
    "Camera": "bvhtune.scene.cameras",
    "camera_path": "bvhtune.scene.cameras",
    "read_cameras": "bvhtune.scene.cameras",
    "write_cameras": "bvhtune.scene.cameras",
    "INDICATOR_NAMES": "bvhtune.scene.indicators",
    "compute_indicators": "bvhtune.scene.indicators",
    "indicator_table": "bvhtune.scene.indicators",
    "normalise_indicators": "bvhtune.scene.indicators",
}
__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
