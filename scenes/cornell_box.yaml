# The Cornell box (McGuire's OBJ in meshes/, see meshes/SOURCES.md), for renderer
# checks: diffuse walls and one emissive ceiling light.  Schema: bvhtune/scene/loader.py.
name: cornell_box
meshes:
  - file: meshes/CornellBox-Original.obj
cameras:
  - {position: [0, 1, 3.4], target: [0, 1, 0], vertical_fov: 40}
  - {position: [0.6, 1.3, 2.6], target: [0, 0.9, 0], vertical_fov: 45}
