"""Scenes, camera paths and the 17 indicators (paper §3.2, Table 2, §4.2, §5, §5.2.1).

* :func:`load_scene` reads a scene file (``scenes/*.yaml``: mesh files or a procedural
  stand-in, materials, lights, environment, camera control points) or a bare mesh file.
* :mod:`bvhtune.scene.model`: :class:`Scene`, :class:`Material`, :class:`Environment`.
* :mod:`bvhtune.scene.standins`: the seven stand-ins for the paper's scenes (§5).
* :mod:`bvhtune.scene.cameras`: :class:`Camera`, the Catmull–Rom camera path, CSV tables.
* :mod:`bvhtune.scene.indicators`: the 17 Table 2 indicators and their §4.2 normalisation.
"""

from bvhtune.lazy import lazy_exports

#: each sub-module and the public names it defines, imported on first use (bvhtune.lazy)
__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "loader": ("load_scene", "SceneFileError", "SceneWarning"),
    "model": ("Scene", "Material", "Environment"),
    "cameras": ("Camera", "camera_path", "read_cameras", "write_cameras"),
    "indicators": ("INDICATOR_NAMES", "compute_indicators", "indicator_table",
                   "normalise_indicators"),
})
