"""Faults of the command line (issue 14): every bad value and every refused build or
unwritable output is a message naming the option, file or configuration and exit code 2,
never a traceback."""

from __future__ import annotations

import json

import pytest

from bvhtune.cli.main import main


def _run(argv, capsys):
    """(exit code, stderr) of ``bvhtune ARGV``; argparse errors exit through SystemExit."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


DEPTH_1 = json.dumps({"maxDepth": 1})


@pytest.mark.parametrize("command", [
    ["bvh-info"],
    ["render", "--width", "8", "--height", "6"],
    ["bench-trace", "--rays", "64", "--repeats", "1"],
])
def test_an_embree_build_failure_is_exit_2_naming_the_message_and_configuration(
        command, mesh_dir, tmp_path, capsys):
    mesh = str(mesh_dir / "bunny.obj")
    argv = [command[0], "--scene" if command[0] == "render" else "--mesh", mesh, *command[1:],
            "--config", DEPTH_1]
    if command[0] == "render":
        argv += ["--out", str(tmp_path / "x.png")]
    code, err = _run(argv, capsys)
    assert code == 2, err
    assert "Traceback" not in err
    assert "depth limit reached" in err
    assert '"maxDepth": 1' in err  # the configuration that was refused


@pytest.mark.parametrize("option, value", [
    ("--rays", "0"), ("--repeats", "0"), ("--subdivide", "-1"), ("--seed", "-1"),
    ("--threads", "0"),
])
def test_bench_trace_refuses_bad_counts_naming_the_option(option, value, mesh_dir, capsys):
    code, err = _run(["bench-trace", "--mesh", str(mesh_dir / "bunny.obj"), option, value],
                     capsys)
    assert code == 2
    assert f"argument {option}" in err and repr(value) in err


@pytest.mark.parametrize("argv, option", [
    (["tune", "--scene", "s.yaml", "--cameras", "c.csv", "--out", "o", "--seed", "-1"], "--seed"),
    (["tune", "--scene", "s.yaml", "--cameras", "c.csv", "--out", "o", "--iterations", "0"],
     "--iterations"),
    (["tune", "--scene", "s.yaml", "--cameras", "c.csv", "--out", "o", "--detail", "nan"],
     "--detail"),
    (["evaluate", "--traces", "t", "--out", "o", "--seed", "-1"], "--seed"),
    (["evaluate", "--traces", "t", "--out", "o", "--learning-rate", "nan"], "--learning-rate"),
    (["evaluate", "--traces", "t", "--out", "o", "--ridge-alpha", "inf"], "--ridge-alpha"),
    (["evaluate", "--traces", "t", "--out", "o", "--train-fraction", "1"], "--train-fraction"),
    (["render", "--scene", "s.yaml", "--out", "x.png", "--exposure", "nan"], "--exposure"),
    (["render", "--scene", "s.yaml", "--out", "x.png", "--exposure", "0"], "--exposure"),
])
def test_bad_values_are_named(argv, option, capsys):
    code, err = _run(argv, capsys)
    assert code == 2
    assert f"argument {option}" in err


@pytest.mark.parametrize("argv, message", [
    # checked when the command starts (the estimators' defaults are not the parser's)
    (["evaluate", "--traces", "t", "--out", "o", "--step", "sideways"],
     "--step: 'sideways' is not a step rule; the rules are normalised, bounded"),
    (["tradeoff", "hybrid-run", "--traces", "t", "--scene-path", "{scene}.yaml",
      "--cameras-path", "{scene}.csv", "--indicators", "{scene}.csv", "--out", "o",
      "--step", "sideways"], "--step: 'sideways' is not a step rule"),
])
def test_a_bad_step_rule_is_named_before_anything_is_read(argv, message, capsys):
    code, err = _run(argv, capsys)
    assert code == 2
    assert message in err


def test_tonemap_refuses_a_nan_exposure():
    import numpy as np

    from bvhtune.render.film import tonemap

    with pytest.raises(ValueError, match="exposure"):
        tonemap(np.ones((2, 2, 3)), exposure=float("nan"))


def test_an_output_below_a_file_is_named(mesh_dir, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    code, err = _run(["render", "--scene", str(mesh_dir / "bunny.obj"), "--width", "4",
                      "--height", "4", "--out", str(blocker / "x.png")], capsys)
    assert code == 2, err
    assert str(blocker) in err and "Traceback" not in err


def _beyond_memory_side() -> int:
    """An image side whose square image needs more memory than this machine has."""
    import math

    from bvhtune.cli.limits import BYTES_PER_PIXEL, available_memory

    available = available_memory()
    if available is None:
        pytest.skip("available memory unknown")
    return 2 * math.isqrt(available // BYTES_PER_PIXEL) + 2


@pytest.mark.parametrize("command", ["render", "preview", "tune"])
def test_an_image_too_large_for_memory_is_refused_up_front(command, repo_root, tmp_path, capsys):
    side = str(_beyond_memory_side())
    argv = [command, "--scene", str(repo_root / "scenes" / "sponza.yaml"), "--width", side,
            "--height", side, "--out", str(tmp_path / "x.png")]
    if command == "tune":
        argv += ["--cameras", str(tmp_path / "never_read.csv")]
    code, err = _run(argv, capsys)
    assert code == 2, err
    assert f"--width {side} --height {side}" in err and "GiB of memory" in err


@pytest.mark.parametrize("command", ["render", "cameras"])
def test_a_detail_too_large_for_memory_is_refused_up_front(command, repo_root, tmp_path, capsys):
    from bvhtune.cli.limits import BYTES_PER_TRIANGLE, available_memory
    from bvhtune.scene.loader import load_scene

    scene = repo_root / "scenes" / "sponza.yaml"
    available = available_memory()
    if available is None:
        pytest.skip("available memory unknown")
    detail = 2 * available / BYTES_PER_TRIANGLE / len(load_scene(scene, detail=1.0).triangles)
    code, err = _run([command, "--scene", str(scene), "--detail", repr(detail),
                      "--out", str(tmp_path / "x.png")], capsys)
    assert code == 2, err
    assert f"--detail {detail:g}" in err and "GiB of memory" in err


def test_each_module_registers_the_commands_main_routes_to_it():
    """main.COMMANDS says which module owns which sub-command, so a command line imports
    only its own; a command added to a module but not to the map would be unreachable."""
    import argparse
    import importlib

    from bvhtune.cli.main import COMMANDS, build_parser

    for module, names in COMMANDS.items():
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(module).register(sub)
        assert tuple(sorted(sub.choices)) == tuple(sorted(names)), module
    everything = build_parser()._subparsers._group_actions[0].choices
    assert sorted(everything) == sorted(n for names in COMMANDS.values() for n in names)
    # a command line registers only its command's module; no command registers them all
    assert list(build_parser(["plot", "--help"])._subparsers._group_actions[0].choices) == [
        "plot", "summary", "estimate"]
    assert len(build_parser(["--help"])._subparsers._group_actions[0].choices) == len(everything)
