"""Textures and cut-outs (issue 17): map_Kd sampled by UV (sRGB to linear, bilinear, repeat),
map_d cut-outs in closest hit and any hit, their counters, the warnings and diffuse_ratio.

The OBJ/MTL files and images are in tests/data/textures (written by its make_textures.py,
which says what each holds)."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.bvh.traverse import trace_any, trace_closest
from bvhtune.render.session import RenderSession
from bvhtune.render.textures import pack_textures, sample_texture, scene_alpha_mask
from bvhtune.scene import load_scene
from bvhtune.scene.cameras import Camera
from bvhtune.scene.indicators import compute_indicators
from bvhtune.scene.loader import SceneWarning
from bvhtune.scene.textures import read_texture, srgb_to_linear

from naive import _moller_trumbore_all, _watertight_all

DATA = Path(__file__).resolve().parent / "data" / "textures"
#: sRGB code 128 decoded by hand: ((128 / 255 + 0.055) / 1.055) ** 2.4
GREY = 0.21586050011389926

CONFIGS = [RECOMMENDED, BuildConfig(branchingFactor=4, maxLeafSize=4),
           BuildConfig(branchingFactor=8, compact=True), BuildConfig(robust=True)]


def scene_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scene.yaml"
    path.write_text(text.replace("DATA", str(DATA)), encoding="utf-8")
    return path


def quiet_load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        return load_scene(path)


# --------------------------------------------------------------------------- sampling
def test_srgb_transfer_function_by_hand():
    np.testing.assert_allclose(srgb_to_linear([0.0, 0.04045, 0.5, 128 / 255, 1.0]),
                               [0.0, 0.04045 / 12.92, 0.21404114048223255, GREY, 1.0],
                               rtol=1e-12)


def test_bilinear_repeat_lookups_in_linear_light_by_hand():
    # ramp.png: two texels, codes 0 and 128, centres at s = 0.25 and 0.75
    ramp = read_texture(DATA / "ramp.png")
    s = np.array([0.25, 0.75, 0.5, 0.625, 0.0, 1.25, -0.75, 7.75])
    rgb, alpha = sample_texture(ramp, np.column_stack([s, np.full_like(s, 0.3)]))
    expected = np.array([0.0, GREY, GREY / 2, 0.75 * GREY,
                         GREY / 2,   # s = 0 wraps: half texel 1, half texel 0
                         0.0, 0.0, GREY])
    for c in range(3):
        np.testing.assert_allclose(rgb[:, c], expected, rtol=1e-12, atol=1e-15)
    # filtered in linear light, not decoded after filtering the codes (that gives 0.0513)
    assert rgb[2, 0] == pytest.approx(0.10793025005694963, rel=1e-12)
    np.testing.assert_array_equal(alpha, 1.0)   # a greyscale image is opaque


@pytest.mark.parametrize("image", ["quadrants.png", "quadrants.tga"])
def test_quadrants_orientation_v0_is_the_bottom_row(image):
    tex = read_texture(DATA / image)
    st = [(0.25, 0.75), (0.75, 0.75), (0.25, 0.25), (0.75, 0.25)]
    rgb, _ = sample_texture(tex, st)
    np.testing.assert_allclose(rgb, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [GREY] * 3], rtol=1e-12)


def test_jpeg_reads_within_one_code():
    png = read_texture(DATA / "quadrants.png").texels.astype(int)
    jpg = read_texture(DATA / "quadrants.jpg").texels.astype(int)
    assert np.abs(png - jpg).max() <= 3   # JPEG is lossy; the quadrants are still there


def test_palette_and_16_bit_images_read_as_8_bit_rgba():
    # a voxel export's palette texture, and a 16-bit greyscale map scaled rather than clipped
    np.testing.assert_array_equal(read_texture(DATA / "palette.png").texels,
                                  [[[255, 0, 0, 255], [0, 0, 255, 255]]])
    np.testing.assert_array_equal(read_texture(DATA / "grey16.png").texels,
                                  [[[0, 0, 0, 255], [255, 255, 255, 255]]])


def test_alpha_mask_bilinear_edge_at_half():
    mask = read_texture(DATA / "mask.png", "m")
    s = np.array([0.02, 0.25, 0.49, 0.51, 0.75, 0.98])
    _, alpha = sample_texture(mask, np.column_stack([s, np.full_like(s, 0.5)]))
    assert list(alpha >= 0.5) == [True, True, True, False, False, False]
    np.testing.assert_allclose(alpha[[1, 4]], [1.0, 0.0])


# --------------------------------------------------------------------------- loading
def test_uv_seams_are_separate_vertices():
    scene = load_scene(DATA / "seam.obj")
    # 6 positions, 8 distinct v/vt pairs: the shared edge's positions appear twice
    assert len(scene.vertices) == 8
    at = {}
    for vertex, uv in zip(scene.vertices.tolist(), scene.uvs.tolist()):
        at.setdefault(tuple(vertex), set()).add(tuple(uv))
    assert at[(1.0, 0.0, 0.0)] == {(1.0, 0.0), (0.0, 0.0)}
    assert at[(1.0, 1.0, 0.0)] == {(1.0, 1.0), (0.0, 1.0)}


@pytest.mark.parametrize("written", ["mask.png", "MASK.PNG", "sub\\Mask.png",
                                     "C:\\Users\\someone\\mask.png"])
def test_texture_files_as_exporters_write_them_are_found(written):
    from bvhtune.scene.loader import _find_texture

    assert _find_texture(DATA, written) == DATA / "mask.png"
    assert _find_texture(DATA, "no_such_texture.png") is None


def test_map_kd_replaces_kd_and_map_d_reads_alpha_or_luminance():
    scene = load_scene(DATA / "textured_quad.obj")
    (quad,) = scene.materials
    assert quad.kind == "diffuse" and quad.texture is not None  # Kd 0 0 0 beside the map
    np.testing.assert_allclose(quad.albedo, (1 + GREY) / 4)      # the map's linear mean
    masked = load_scene(DATA / "masked_quads.obj")
    leaf = masked.materials[masked.material_index("leaf")]
    assert leaf.alpha_texture.channel == "m" and leaf.texture is None
    grey = load_scene(DATA / "masked_quads_grey.obj")
    leaf = grey.materials[grey.material_index("leaf")]
    assert leaf.alpha_texture.channel == "l"   # no alpha channel: the luminance
    np.testing.assert_array_equal(leaf.alpha_texture.texels[..., 3],
                                  masked.materials[masked.material_index("leaf")]
                                  .alpha_texture.texels[..., 3])
    assert masked.summary()["alpha_tested_triangles"] == 2


def test_missing_and_unreadable_textures_warn_naming_both_files_and_keep_kd(tmp_path):
    path = scene_file(tmp_path, "meshes:\n  - file: DATA/missing_texture.obj\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_scene(path)
    messages = [str(w.message) for w in caught if issubclass(w.category, SceneWarning)]
    assert len(messages) == 2, messages
    missing = next(m for m in messages if "no_such_texture.png" in m)
    for part in (str(path), "meshes[0]", "missing_texture.obj",
                 f"material library {DATA / 'missing_texture.mtl'}",
                 "texture file no_such_texture.png not found", "material 'lost' keeps its Kd"):
        assert part in missing, (part, missing)
    unreadable = next(m for m in messages if "unreadable.png" in m)
    assert "missing_texture.mtl" in unreadable and "cannot be read as an image" in unreadable
    assert "material 'broken' keeps its Kd" in unreadable
    lost = scene.materials[scene.material_index("lost")]
    broken = scene.materials[scene.material_index("broken")]
    np.testing.assert_allclose(lost.albedo, [0.2, 0.4, 0.6])
    np.testing.assert_allclose(broken.albedo, [0.6, 0.4, 0.2])
    assert lost.texture is None and broken.texture is None and scene.uvs is None


def test_diffuse_ratio_uses_the_textured_albedo(tmp_path):
    camera = Camera((0, 0, 3), (0, 0, 0), 45)
    textured = load_scene(DATA / "glossy_textured.obj")
    assert textured.materials[0].kind == "diffuse"   # the white map's mean, not Kd 0
    assert compute_indicators(textured, camera)["diffuse_ratio"] == pytest.approx(1.0)
    # the same files without the image: Kd 0 < Ks, so glossy with alpha sqrt(2 / (50 + 2))
    for name in ("glossy_textured.obj", "glossy_textured.mtl"):
        shutil.copy(DATA / name, tmp_path / name)
    plain = quiet_load(tmp_path / "glossy_textured.obj")
    assert plain.materials[0].kind == "glossy"
    assert compute_indicators(plain, camera)["diffuse_ratio"] == pytest.approx(
        np.sqrt(2.0 / 52.0))


# --------------------------------------------------------------------------- rendering
@pytest.mark.parametrize("mesh", ["textured_quad.obj", "textured_quad_tga.obj"])
def test_textured_quad_in_a_furnace_shows_its_texture(tmp_path, mesh):
    # uniform environment 1, one bounce, nothing else in view: every sample is exactly the
    # albedo at its hit, so a pixel inside a quadrant is that quadrant's linear colour
    path = scene_file(tmp_path, f"meshes:\n  - file: DATA/{mesh}\n"
                                "environment: {top: 1, bottom: 1}\n"
                                "cameras:\n  - {position: [0, 0, 2], target: [0, 0, 0], "
                                "vertical_fov: 45}\n")
    scene = load_scene(path)
    session = RenderSession(scene, width=16, height=16, max_bounces=1, seed=1)
    image = session.render_progressive(RECOMMENDED, scene.camera_points[0], spp=2).image
    # pixels whose footprints lie more than half a texel inside a quadrant (s, t in
    # [1/16, 7/16] or [9/16, 15/16]): there bilinear filtering returns the quadrant's colour
    inside = [*range(1, 6)]
    far = [*range(10, 15)]
    quadrant = {"red": image[np.ix_(inside, inside)], "green": image[np.ix_(inside, far)],
                "blue": image[np.ix_(far, inside)], "grey": image[np.ix_(far, far)]}
    colours = {"red": [1, 0, 0], "green": [0, 1, 0], "blue": [0, 0, 1], "grey": [GREY] * 3}
    for name, pixels in quadrant.items():
        np.testing.assert_allclose(pixels, np.broadcast_to(colours[name], pixels.shape),
                                   rtol=1e-12, atol=1e-15, err_msg=name)
    assert session.alpha is None and session.last_alpha == (0, 0)


def _masked():
    scene = load_scene(DATA / "masked_quads.obj")
    table, _, cut_outs = pack_textures(scene.materials)
    return scene, scene_alpha_mask(scene, table, cut_outs)


def _brute_force_with_cut_outs(scene, origins, directions, robust):
    """Closest hits by testing every triangle, skipping hits on the leaf where the mask
    cuts: the leaf spans [-1, 1]^2 with s = (x + 1) / 2, and mask.png keeps s <= 0.5,
    computed here from the hit point, not from the texture code."""
    tri = scene.vertices.astype(np.float64)[scene.triangles]
    leaf = scene.material_index("leaf")
    cut_tri = scene.triangle_material == leaf
    t_out = np.full(len(origins), np.inf)
    prim_out = np.full(len(origins), -1)
    for i, (o, d) in enumerate(zip(origins, directions)):
        t, _, _ = (_watertight_all if robust else _moller_trumbore_all)(tri, o, d)
        x = o[0] + t * d[0]
        cut = cut_tri & np.isfinite(t) & ((x + 1.0) / 2.0 > 0.5)
        t = np.where((t > 0) & ~cut, t, np.inf)
        if np.isfinite(t.min()):
            prim_out[i] = int(np.flatnonzero(t == t.min())[0])
            t_out[i] = t.min()
    return t_out, prim_out


@pytest.mark.parametrize("config", CONFIGS, ids=lambda c: c.to_json() if hasattr(c, "to_json") else str(c))
def test_closest_hit_skips_the_cut_part_as_brute_force_does(config):
    scene, mask = _masked()
    rng = np.random.default_rng(7)
    n = 3000
    origins = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-1.5, 1.5, n),
                               np.full(n, 3.0)])
    targets = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), np.zeros(n)])
    directions = targets - origins
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    bvh = build_bvh(scene.vertices, scene.triangles, config)
    got = trace_closest(bvh, origins, directions, alpha=mask)
    t, prim = _brute_force_with_cut_outs(scene, origins, directions, config.robust)
    np.testing.assert_array_equal(got["prim"], prim)
    np.testing.assert_allclose(got["t"][prim >= 0], t[prim >= 0], rtol=1e-12)
    leaf = scene.triangle_material[np.maximum(prim, 0)] == scene.material_index("leaf")
    wall_behind_cut = (prim >= 0) & ~leaf
    assert (prim >= 0).any() and leaf.any() and wall_behind_cut.any()
    assert got["alpha_tests"] >= leaf.sum() and got["alpha_skipped"] > 0
    # without the mask the leaf is a solid square
    plain = trace_closest(bvh, origins, directions)
    assert "alpha_tests" not in plain
    assert np.count_nonzero(scene.triangle_material[plain["prim"][plain["prim"] >= 0]]
                            == scene.material_index("leaf")) > leaf.sum()


@pytest.mark.parametrize("config", CONFIGS[:3])
def test_shadow_rays_pass_through_the_cut_part_and_are_counted(config):
    scene, mask = _masked()
    grid = np.linspace(-0.95, 0.95, 20) + 0.0123   # off the leaf's diagonal and its edge
    x, y = (a.ravel() for a in np.meshgrid(grid, grid + 0.031))
    keep = np.abs(x - y) > 1e-3
    x, y = x[keep], y[keep]
    origins = np.column_stack([x, y, np.full(len(x), 1e-3)])   # on the wall, towards +z
    directions = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    bvh = build_bvh(scene.vertices, scene.triangles, config)
    got = trace_any(bvh, origins, directions, 0.0, 5.0, alpha=mask)
    through_cut = (x + 1.0) / 2.0 > 0.5
    np.testing.assert_array_equal(got["hit"], ~through_cut)
    assert got["alpha_tests"] == len(x)           # each ray meets one leaf triangle once
    assert got["alpha_skipped"] == int(through_cut.sum())
    assert trace_any(bvh, origins, directions, 0.0, 5.0)["hit"].all()   # no mask: all blocked


def test_render_counts_skipped_hits_and_lights_the_wall_through_the_cut(tmp_path):
    path = scene_file(tmp_path, "meshes:\n  - file: DATA/masked_quads.obj\n"
                                "materials:\n  lamp: {kind: emissive, emission: 4}\n"
                                "lights:\n  - corners: [[-3, -3, 4], [-3, 3, 4], [3, 3, 4], "
                                "[3, -3, 4]]\n    material: lamp\n"
                                "environment: {top: 1, bottom: 1}\n"
                                "cameras:\n  - {position: [0, 0, 3], target: [0, 0, 0], "
                                "vertical_fov: 40}\n")
    scene = load_scene(path)
    session = RenderSession(scene, width=16, height=16, max_bounces=1, seed=2)
    m = session.measure(RECOMMENDED, scene.camera_points[0])
    assert m.alpha_tests > 0 and 0 < m.alpha_skipped < m.alpha_tests
    image = session.last_image
    # the left half is the opaque leaf, the right half the wall seen through the cut
    assert image[:, 1:7].mean() > 0 and image[:, 9:15].mean() > 0
    assert not np.allclose(image[:, 1:7].mean(), image[:, 9:15].mean())


def test_imfchan_ignored_options_and_unused_colour_maps_are_reported(tmp_path):
    for name in ("mask.png", "quadrants.png"):
        shutil.copy(DATA / name, tmp_path / name)
    (tmp_path / "options.obj").write_text(
        (DATA / "masked_quads.obj").read_text().replace("masked_quads.mtl", "options.mtl")
        .replace("usemtl wall", "usemtl chrome"))
    (tmp_path / "options.mtl").write_text(
        "newmtl leaf\nKd 0.5 0.5 0.5\nmap_d -imfchan r -s 2 2 1 mask.png\n"
        "newmtl chrome\nKd 0 0 0\nKs 1 1 1\nillum 3\nmap_Kd -clamp off quadrants.png\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_scene(tmp_path / "options.obj")
    messages = [str(w.message) for w in caught if issubclass(w.category, SceneWarning)]
    assert len(messages) == 2, messages
    assert any("options.mtl: texture options -s are not supported and were ignored" in m
               for m in messages)   # -imfchan is honoured and -clamp off is the default
    assert any("1 material (chrome) has map_Kd but is glossy, a mirror or glass" in m
               for m in messages)
    leaf = scene.materials[scene.material_index("leaf")]
    assert leaf.alpha_texture.channel == "r" and leaf.alpha_texture.coverage == 1.0
    chrome = scene.materials[scene.material_index("chrome")]
    assert chrome.kind == "specular" and chrome.texture is None


def _numpy_mask_alpha(mask_values, s, t):
    """Bilinear, repeat-wrapped lookup written independently of the kernels (numpy)."""
    h, w = mask_values.shape
    x = s * w - 0.5
    y = (1.0 - t) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    i0, j0 = x0.astype(np.int64) % w, y0.astype(np.int64) % h
    i1, j1 = (i0 + 1) % w, (j0 + 1) % h
    top = mask_values[j0, i0] + fx * (mask_values[j0, i1] - mask_values[j0, i0])
    bottom = mask_values[j1, i0] + fx * (mask_values[j1, i1] - mask_values[j1, i0])
    return top + fy * (bottom - top)


@pytest.mark.parametrize("config", CONFIGS, ids=["default", "bvh4-leaf4", "bvh8-compact", "robust"])
def test_cut_outs_on_every_triangle_of_a_real_mesh_match_brute_force(config):
    from bvhtune.bvh.traverse import make_alpha_mask

    scene = quiet_load(Path(__file__).resolve().parents[1] / "scenes" / "meshes"
                       / "CornellBox-Original.obj")
    rng = np.random.default_rng(11)
    uvs = rng.uniform(-2.0, 3.0, (len(scene.vertices), 2)).astype(np.float32)
    codes = rng.integers(0, 256, (3, 5)).astype(np.uint8)       # a 5 x 3 random mask
    texels = np.zeros((3, 5, 4), np.uint8)
    texels[..., 3] = codes
    mask = make_alpha_mask(np.zeros(scene.num_triangles, np.int32), uvs, texels, [0], [5], [3])
    lo, hi = scene.bounds
    n = 2000
    origins = lo + (hi - lo) * rng.uniform(0.05, 0.95, (n, 3))
    directions = rng.normal(size=(n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    tmax = 0.4 * scene.diagonal
    bvh = build_bvh(scene.vertices, scene.triangles, config)
    closest = trace_closest(bvh, origins, directions, alpha=mask)
    shadow = trace_any(bvh, origins, directions, 0.0, tmax, alpha=mask)

    tri = scene.vertices.astype(np.float64)[scene.triangles]
    corner_uv = uvs.astype(np.float64)[scene.triangles]          # (T, 3, 2)
    values = codes.astype(np.float64) / 255.0
    want_prim = np.full(n, -1)
    want_t = np.full(n, np.inf)
    want_hit = np.zeros(n, bool)
    for i, (o, d) in enumerate(zip(origins, directions)):
        t, u, v = (_watertight_all if config.robust else _moller_trumbore_all)(tri, o, d)
        w = 1.0 - u - v
        s_coord = w * corner_uv[:, 0, 0] + u * corner_uv[:, 1, 0] + v * corner_uv[:, 2, 0]
        t_coord = w * corner_uv[:, 0, 1] + u * corner_uv[:, 1, 1] + v * corner_uv[:, 2, 1]
        finite = np.isfinite(t) & (t > 0)
        kept = np.zeros(len(t), bool)
        kept[finite] = _numpy_mask_alpha(values, s_coord[finite], t_coord[finite]) >= 0.5
        t = np.where(kept, t, np.inf)
        if np.isfinite(t.min()):
            want_prim[i] = int(np.flatnonzero(t == t.min())[0])
            want_t[i] = t.min()
        want_hit[i] = bool(np.any(t < tmax))
    np.testing.assert_array_equal(closest["prim"], want_prim)
    np.testing.assert_allclose(closest["t"][want_prim >= 0], want_t[want_prim >= 0], rtol=1e-12)
    np.testing.assert_array_equal(shadow["hit"], want_hit)
    assert closest["alpha_skipped"] > 0 and shadow["alpha_skipped"] > 0
    # every skipped hit was an alpha test; any hit stops at its first kept candidate
    assert closest["alpha_tests"] > closest["alpha_skipped"]
    assert shadow["alpha_tests"] - shadow["alpha_skipped"] == int(want_hit.sum())


def test_render_json_reports_the_cut_out_counters(tmp_path, capsys):
    import json

    from bvhtune.cli.main import main

    path = scene_file(tmp_path, "meshes:\n  - file: DATA/masked_quads.obj\n"
                                "environment: {top: 1, bottom: 1}\n"
                                "cameras:\n  - {position: [0, 0, 3], target: [0, 0, 0], "
                                "vertical_fov: 40}\n")
    out = tmp_path / "frame.png"
    assert main(["render", "--scene", str(path), "--width", "12", "--height", "12", "--spp", "1",
                 "--max-bounces", "1", "--out", str(out), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    # primary rays meet the cut-out leaf in every pixel; the cut half is skipped
    assert record["alpha_tests"] > 0 and 0 < record["alpha_skipped"] < record["alpha_tests"]
