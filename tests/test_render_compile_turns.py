"""Processes warming up together take turns at the render kernel's specialisations
(bvhtune.render._kernel_cache.compile_in_turns, called by RenderSession's warm-up).

A task whose lock is held elsewhere is put off, the others run first, and the put-off task
runs once the lock is free; the lock is another open file description here (flock locks
conflict between those as between processes).
"""

from __future__ import annotations

import fcntl
import os
import threading
import time

import numpy as np
import pytest

from bvhtune.render._kernel_cache import compile_in_turns, turn_lock_prefix
from bvhtune.render.integrator import _render_tiles


def _hold(path):
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    return fd


def test_a_held_specialisation_is_put_off_until_its_lock_is_free(tmp_path):
    prefix = str(tmp_path / "index.compile-")
    held = _hold(prefix + "w8-plain.lock")
    ran, result = [], {}

    def tasks():
        return [(key, lambda key=key: ran.append(key)) for key in ("w8-plain", "w4-plain",
                                                                   "w2-plain", "w2-plain")]

    worker = threading.Thread(target=lambda: result.update(put_off=compile_in_turns(
        tasks(), prefix)))
    worker.start()
    deadline = time.monotonic() + 30
    while len(ran) < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.2)  # the put-off task must still be waiting
    assert ran == ["w4-plain", "w2-plain", "w2-plain"] and worker.is_alive()
    os.close(held)
    worker.join(30)
    assert not worker.is_alive()
    assert ran == ["w4-plain", "w2-plain", "w2-plain", "w8-plain"]
    assert result["put_off"] == ["w8-plain"]
    # every lock is released afterwards: each can be taken again at once
    for key in ("w8-plain", "w4-plain", "w2-plain"):
        os.close(_hold(prefix + key + ".lock"))


def test_a_failing_task_releases_its_lock(tmp_path):
    prefix = str(tmp_path / "index.compile-")

    def fail():
        raise RuntimeError("compile failed")

    try:
        compile_in_turns([("w4-masked", fail)], prefix)
    except RuntimeError:
        pass
    else:
        raise AssertionError("the task's error must propagate")
    os.close(_hold(prefix + "w4-masked.lock"))


def test_without_a_cache_the_tasks_run_in_order():
    ran = []
    assert compile_in_turns([(k, lambda k=k: ran.append(k)) for k in "abc"], None) == []
    assert ran == ["a", "b", "c"]


def test_the_render_kernel_has_its_locks_beside_numba_s_index():
    prefix = turn_lock_prefix(_render_tiles)
    assert prefix is not None and prefix.endswith(".nbi.compile-")
    assert os.path.isdir(os.path.dirname(prefix))


def test_an_optional_held_specialisation_is_dropped_not_waited_for(tmp_path):
    prefix = str(tmp_path / "index.compile-")
    held = _hold(prefix + "w8-plain.lock")
    ran, result = [], {}
    worker = threading.Thread(target=lambda: result.update(put_off=compile_in_turns(
        [(key, lambda key=key: ran.append(key)) for key in ("w2-plain", "w8-plain",
                                                            "w4-plain")],
        prefix, optional={"w8-plain", "w4-plain"})))
    worker.start()
    try:
        worker.join(30)
        assert not worker.is_alive(), "an optional task's lock was waited for"
    finally:
        os.close(held)
        worker.join(30)
    # the free optional task ran (a fresh install's compilation, shared), the held one not
    assert ran == ["w2-plain", "w4-plain"] and result["put_off"] == ["w8-plain"]


def test_a_session_needing_one_width_does_not_wait_for_the_others(tmp_path):
    """A preview (widths=(2,)) while other processes compile BVH4 and BVH8: it warms up
    without waiting for them, and a BVH8 frame rendered later is still timed without its
    compilation (RenderSession.render repeats a frame that compiled)."""
    import trimesh

    from bvhtune.bvh.config import BuildConfig
    from bvhtune.render.session import RenderSession
    from bvhtune.scene.cameras import Camera
    from bvhtune.scene.model import Environment, Material, Scene

    box = trimesh.creation.box()
    scene = Scene("box", box.vertices, box.faces, np.zeros(len(box.faces), int),
                  np.zeros(len(box.faces), int), ["box"],
                  [Material("box", "diffuse", albedo=0.5)], Environment(top=1.0, bottom=0.2),
                  [Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), 45.0)])
    prefix = turn_lock_prefix(_render_tiles)
    held = [_hold(prefix + f"w{w}-plain.lock") for w in (4, 8)]
    result = {}
    try:
        worker = threading.Thread(target=lambda: result.update(
            session=RenderSession(scene, 8, 8, max_bounces=1, widths=(2,))))
        worker.start()
        worker.join(120)
        assert not worker.is_alive(), "the warm-up waited for a width it does not need"
    finally:
        for fd in held:
            os.close(fd)
    session = result["session"]
    m = session.measure(BuildConfig(branchingFactor=8), scene.camera_points[0])
    assert m.rays >= 64 and m.render_s > 0
    for wrong in ((3,), (), 4):
        with pytest.raises(ValueError, match="widths"):
            RenderSession(scene, 8, 8, widths=wrong)
