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
