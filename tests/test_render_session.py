"""RenderSession and Measurement (docs/ARCHITECTURE.md contract), the render command line,
previews, and the benchmark's recorded rays."""

from __future__ import annotations

import json
import statistics

import numpy as np
import pytest
import trimesh
from PIL import Image

from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.bvh.traverse import trace_any, trace_closest
from bvhtune.cli.main import main
from bvhtune.render.bench import record_frame_rays
from bvhtune.render.preview import render_preview
from bvhtune.render.session import Measurement, RenderSession
from bvhtune.scene.cameras import Camera
from bvhtune.scene.model import Environment, Material, Scene


def _ball_scene():
    """A diffuse ball on a floor under a sky, lit by a small area light above."""
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    floor_v = np.array([[-2, 0, 2], [2, 0, 2], [2, 0, -2], [-2, 0, -2]], float)
    light_v = np.array([[-0.3, 2, -0.3], [0.3, 2, -0.3], [0.3, 2, 0.3], [-0.3, 2, 0.3]], float)
    quads = np.array([[0, 1, 2], [0, 2, 3]])
    verts = np.concatenate([ball.vertices + (0, 0.5, 0), floor_v, light_v])
    n = len(ball.vertices)
    tris = np.concatenate([ball.faces, quads[:, ::-1] + n, quads + n + 4])
    mat = np.concatenate([np.zeros(len(ball.faces)), [1, 1], [2, 2]]).astype(int)
    return Scene("ball", verts, tris, mat, mat, ["ball", "floor", "light"],
                 [Material("ball", "diffuse", albedo=(0.8, 0.3, 0.2)),
                  Material("floor", "diffuse", albedo=0.6),
                  Material("light", "emissive", albedo=0.5, emission=10.0)],
                 Environment(top=(0.4, 0.5, 0.7), bottom=0.1),
                 [Camera((0.0, 1.0, 3.0), (0.0, 0.5, 0.0), 45.0)])


@pytest.fixture(scope="module")
def scene():
    return _ball_scene()


@pytest.fixture(scope="module")
def session(scene):
    return RenderSession(scene, 32, 24, max_bounces=3, seed=4)


def test_measurement_contract(session, scene):
    m = session.measure(RECOMMENDED, scene.camera_points[0], frame=0, repeats=3)
    assert isinstance(m, Measurement)
    assert len(m.build_repeats) == 3 and len(m.render_repeats) == 3
    assert m.build_s == statistics.median(m.build_repeats)
    assert m.render_s == statistics.median(m.render_repeats)
    assert all(isinstance(v, int) for v in (m.node_visits, m.triangle_tests, m.rays))
    # every pixel casts a camera ray, and at most 1 + 2 * 3 rays in all
    assert 32 * 24 < m.rays <= 32 * 24 * 7
    assert m.node_visits >= m.rays and m.triangle_tests > 0
    again = session.measure(RECOMMENDED, scene.camera_points[0], frame=0)
    assert (again.node_visits, again.triangle_tests, again.rays) == \
        (m.node_visits, m.triangle_tests, m.rays)


def test_counters_follow_the_configuration_but_rays_do_not(session, scene):
    camera = scene.camera_points[0]
    a = session.measure(RECOMMENDED, camera)
    b = session.measure(BuildConfig(maxLeafSize=2, branchingFactor=4), camera)
    assert a.rays == b.rays
    assert (a.node_visits, a.triangle_tests) != (b.node_visits, b.triangle_tests)


def test_a_cameras_frame_is_computed_once_and_other_objects_every_time(session, scene):
    """A Camera is immutable, so the session reuses its frame; any other object with a
    position, target and field of view is read afresh (it may have changed)."""
    from types import SimpleNamespace

    from bvhtune.render.camera import camera_frame
    camera = scene.camera_points[0]
    first = session._camera(camera)
    assert session._camera(camera) is first
    np.testing.assert_array_equal(first, camera_frame(camera, 32, 24))
    other = Camera((1.0, 1.0, 3.0), (0.0, 0.5, 0.0), 30.0)
    assert not np.array_equal(session._camera(other), first)
    loose = SimpleNamespace(position=(0.0, 1.0, 3.0), target=(0.0, 0.5, 0.0), vertical_fov=45.0)
    np.testing.assert_array_equal(session._camera(loose), first)
    assert session.measure(RECOMMENDED, camera).rays == session.measure(RECOMMENDED, loose).rays
    loose.vertical_fov = 30.0
    assert not np.array_equal(session._camera(loose), first)


def test_frames_differ_and_progressive_mean_is_their_mean(session, scene):
    camera = scene.camera_points[0]
    frames = []
    for k in range(3):
        session.measure(RECOMMENDED, camera, frame=k)
        frames.append(session.last_image)
    assert not np.array_equal(frames[0], frames[1])
    result = session.render_progressive(RECOMMENDED, camera, 3)
    assert np.allclose(result.image, np.mean(frames, axis=0), rtol=1e-12, atol=0)
    assert [f.frame for f in result.frames] == [0, 1, 2]
    assert len(result.render_s) == 3 and result.build_s > 0
    assert result.rays == sum(f.rays for f in result.frames)
    assert np.isfinite(result.image).all() and result.image.min() >= 0


def test_progressive_rendering_converges(scene):
    """The error of the running mean against a high-sample reference falls like 1/sqrt(N)."""
    session = RenderSession(scene, 16, 16, seed=1)
    camera = scene.camera_points[0]
    reference = RenderSession(scene, 16, 16, seed=99).render_progressive(
        RECOMMENDED, camera, 256).image
    err = [np.abs(session.render_progressive(RECOMMENDED, camera, n).image - reference).mean()
           for n in (4, 64)]
    assert err[1] < 0.5 * err[0]


def test_infeasible_configuration_raises_embree_error(session, scene):
    with pytest.raises(EmbreeBuildError):
        session.measure(BuildConfig(maxDepth=2, maxLeafSize=1), scene.camera_points[0])


def test_session_rejects_bad_arguments(scene):
    with pytest.raises(ValueError, match="width"):
        RenderSession(scene, 0, 8)
    with pytest.raises(ValueError, match="mode"):
        RenderSession(scene, 8, 8, mode="photon")
    with pytest.raises(ValueError, match="threads"):
        RenderSession(scene, 8, 8, threads=10_000)
    s = RenderSession(scene, 8, 8)
    with pytest.raises(ValueError, match="config"):
        s.measure({"quality": 2}, scene.camera_points[0])
    with pytest.raises(ValueError, match="repeats"):
        s.measure(RECOMMENDED, scene.camera_points[0], repeats=0)
    with pytest.raises(ValueError, match="up vector"):
        s.measure(RECOMMENDED, Camera((0, 0, 0), (0, 1, 0), 45.0))


def test_recorded_rays_are_the_rays_cast(session, scene):
    """The benchmark gives Embree the frame's own rays: replaying them through the traversal
    wrappers reproduces the frame's counters exactly."""
    camera = scene.camera_points[0]
    bvh, _ = session.build(RECOMMENDED)
    rays = record_frame_rays(session, bvh, camera)
    m = session.measure(RECOMMENDED, camera)
    assert len(rays["origins"]) == m.rays
    assert rays["shadow"].any() and rays["closest"].sum() >= 32 * 24
    closest = trace_closest(bvh, rays["origins"][rays["closest"]],
                            rays["directions"][rays["closest"]])
    shadow = trace_any(bvh, rays["origins"][rays["shadow"]], rays["directions"][rays["shadow"]],
                       tmax=rays["tmax"][rays["shadow"]])
    assert closest["node_visits"] + shadow["node_visits"] == m.node_visits
    assert closest["triangle_tests"] + shadow["triangle_tests"] == m.triangle_tests


def test_bench_render_record_is_its_raw_repeats(repo_root):
    """bench-render's ratios are the medians of its own raw repeats, cold and warm, and
    Embree answers the recorded rays as our traversal does (the Cornell box, small frame)."""
    from bvhtune.render.bench import bench_render
    from bvhtune.scene.loader import load_scene

    record = bench_render(load_scene(repo_root / "scenes" / "cornell_box.yaml"), width=24,
                          height=16, repeats=3, threads=1)
    raw = record["raw_seconds"]
    for clocks in ("cpu_1thread", "wall_1thread", "cpu_1thread_warm", "wall_1thread_warm"):
        assert {name: len(times) for name, times in raw[clocks].items()} == {
            "frame": 3, "embree": 3, "traversal": 3}
    med = statistics.median
    cold, warm = raw["cpu_1thread"], raw["cpu_1thread_warm"]
    assert record["ratio_1thread"] == pytest.approx(med(cold["embree"]) / med(cold["frame"]))
    assert record["ratio_1thread_warm"] == pytest.approx(med(warm["embree"]) / med(warm["frame"]))
    assert record["traversal_ratio_1thread_warm"] == pytest.approx(
        med(warm["embree"]) / med(warm["traversal"]))
    assert record["rays"] > record["shadow_rays"] > 0
    assert record["closest_mismatch_fraction"] <= 0.01
    assert record["shadow_mismatch_fraction"] <= 0.01


def test_preview_writes_png(tmp_path, scene):
    summary = render_preview(scene, tmp_path / "p.png", width=20, height=10, spp=2,
                             npy=tmp_path / "p.npy")
    assert Image.open(tmp_path / "p.png").size == (20, 10)
    assert np.load(tmp_path / "p.npy").shape == (10, 20, 3)
    assert summary["image_sha256"] and len(summary["render_s"]) == 2


def test_render_command_json(tmp_path, capsys, repo_root):
    out = tmp_path / "cb.png"
    args = ["render", "--scene", str(repo_root / "scenes" / "cornell_box.yaml"), "--camera", "1",
            "--spp", "2", "--width", "24", "--height", "16", "--render-seed", "3",
            "--config", '{"branchingFactor": 4, "maxLeafSize": 4}', "--out", str(out),
            "--npy", str(tmp_path / "cb.npy"), "--json"]
    assert main(args) == 0
    record = json.loads(capsys.readouterr().out)
    for key in ("build_s", "render_s", "node_visits", "triangle_tests", "rays", "image_sha256"):
        assert key in record
    assert len(record["render_s"]) == 2 and record["config"]["branchingFactor"] == 4
    assert Image.open(out).size == (24, 16)
    image = np.load(tmp_path / "cb.npy")
    assert image.shape == (16, 24, 3)
    # same command, other configuration: same image hash (the image does not depend on it)
    args[args.index("--config") + 1] = '{"quality": 1}'
    assert main(args) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["image_sha256"] == record["image_sha256"]
    assert again["node_visits"] != record["node_visits"]
    assert again["rays"] == record["rays"]


def test_render_command_errors(tmp_path, capsys, repo_root):
    scene = str(repo_root / "scenes" / "cornell_box.yaml")
    assert main(["render", "--scene", scene, "--camera", "500", "--out",
                 str(tmp_path / "x.png")]) == 2
    assert "--camera 500" in capsys.readouterr().err
    assert main(["render", "--scene", scene, "--config", '{"quality": 7}', "--out",
                 str(tmp_path / "x.png")]) == 2
    assert "quality" in capsys.readouterr().err
    assert main(["render", "--scene", str(tmp_path / "missing.yaml"), "--out",
                 str(tmp_path / "x.png")]) == 2


def test_no_kernel_is_compiled_inside_a_measurement_after_the_warm_up(scene):
    """The traversal is specialised per branching factor: the constructor's warm-up must
    compile (or load) every width, so that no measurement's wall time, which the run-time
    estimate uses, includes a compilation."""
    from bvhtune.render.session import _render_tiles

    session = RenderSession(scene, 16, 12, max_bounces=2, seed=1)
    compiled = len(_render_tiles.signatures)
    for config in (BuildConfig(branchingFactor=4, maxLeafSize=4), BuildConfig(branchingFactor=8),
                   BuildConfig(quality=1, branchingFactor=2), BuildConfig(compact=True, robust=True,
                                                                          branchingFactor=8)):
        session.measure(config, scene.camera_points[0])
        assert len(_render_tiles.signatures) == compiled, config


def test_the_garbage_collector_is_paused_inside_the_timed_build_and_frame(session, scene,
                                                                         monkeypatch):
    """A collection brought on by the harness's allocations is not timed as part of a build
    or a frame (bvhtune.bvh.gc_pause): the collector is off inside both timed calls and on
    again after them."""
    import gc

    import bvhtune.render.integrator as integrator
    import bvhtune.render.session as session_module

    seen = []
    real_build, real_tiles = session_module.build_bvh, integrator._render_tiles

    def build(*args, **kwargs):
        seen.append(("build", gc.isenabled()))
        return real_build(*args, **kwargs)

    class Tiles:  # render_frame calls the module's kernel; the session counts its overloads
        overloads = real_tiles.overloads

        def __call__(self, *args):
            seen.append(("frame", gc.isenabled()))
            return real_tiles(*args)

    monkeypatch.setattr(session_module, "build_bvh", build)
    monkeypatch.setattr(integrator, "_render_tiles", Tiles())
    assert gc.isenabled()
    session.measure(RECOMMENDED, scene.camera_points[0], repeats=2)
    assert seen == [("build", False)] * 2 + [("frame", False)] * 2
    assert gc.isenabled()


def test_gc_paused_restores_the_collector_as_it_found_it():
    import gc
    import time

    from bvhtune.bvh.gc_pause import gc_paused, timed

    assert gc.isenabled()
    with pytest.raises(RuntimeError):
        with gc_paused():
            with gc_paused():
                assert not gc.isenabled()
            assert not gc.isenabled()  # the outer block still holds it off
            raise RuntimeError("a failed measurement")
    assert gc.isenabled()
    gc.disable()
    try:
        with gc_paused():
            pass
        assert not gc.isenabled()  # a caller's own choice is kept
    finally:
        gc.enable()
    enabled, seconds = timed(gc.isenabled, (time.perf_counter,))
    assert enabled is False and len(seconds) == 1 and gc.isenabled()
