"""The ``bvhtune`` command line.  Each stage registers its own sub-commands.

Every sub-command module exposes ``register(subparsers)``; it adds its parsers and sets
``func`` to a callable taking the parsed namespace and returning an exit code.  Errors a
user can fix (bad files, fields or parameters) are reported on stderr with a non-zero exit.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: sub-command modules, in the order of the data flow, each with the sub-commands it registers
#: (tests/test_faults_cli.py checks the names against what each module really registers)
COMMANDS = {
    "bvhtune.cli.bvh_commands": ("bench-trace", "bvh-info"),
    "bvhtune.cli.scene_commands": ("cameras", "indicators", "scene-info"),
    "bvhtune.cli.render_commands": ("bench-render", "preview", "render"),
    "bvhtune.cli.tune_commands": ("collect-traces", "tune"),
    "bvhtune.cli.evaluate_commands": ("evaluate", "metrics"),
    "bvhtune.cli.confirm_commands": ("confirm",),
    "bvhtune.cli.plot_commands": ("estimate", "plot", "summary"),
    "bvhtune.cli.tradeoff_commands": ("tradeoff",),
    "bvhtune.cli.sensitivity_commands": ("sensitivity",),
}
COMMAND_MODULES = tuple(COMMANDS)


class UserError(Exception):
    """An error caused by input the user can fix; printed without a traceback."""


def _modules_for(argv: list[str]) -> tuple[str, ...]:
    """The sub-command modules a command line needs: only the named command's module.

    Registering a module imports what its options' defaults come from (the estimators,
    scipy, numba), about 2 s of CPU for all of them, and the workflow runs ``bvhtune``
    about a hundred times: a plot job has no need of scikit-learn.  Without a known
    command (``bvhtune``, ``bvhtune --help``, a typo) every module is registered, so the
    help and argparse's "invalid choice" message list them all.
    """
    first = next((a for a in argv if not a.startswith("-")), None)
    for module, names in COMMANDS.items():
        if first in names:
            return (module,)
    return COMMAND_MODULES


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser: with every sub-command, or given a command line only the one it names."""
    parser = argparse.ArgumentParser(
        prog="bvhtune",
        description="Hybrid online autotuning of Embree BVH parameters (EGPGV 2019 reproduction)",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES if argv is None else _modules_for(argv):
        importlib.import_module(name).register(sub)
    return parser


def _configuration(exc, args) -> str:
    """The configuration an :class:`EmbreeBuildError` was raised for, as JSON."""
    import json

    config = getattr(exc, "config", None)
    if config is not None and hasattr(config, "to_dict"):
        return json.dumps(config.to_dict(), sort_keys=True)
    if config is not None:
        return json.dumps(config, sort_keys=True, default=str)
    # not attached to the error: the command's own --config (or the recommended one)
    return getattr(args, "config", None) or "the recommended configuration"


def _file_error(exc: OSError) -> str:
    """An OSError as "<path>: <reason>" (its str() alone may not say which file)."""
    reason = exc.strerror or str(exc)
    paths = [str(p) for p in (exc.filename, exc.filename2) if p is not None]
    if not paths:
        return f"file system error: {reason}"
    if isinstance(exc, (FileExistsError, NotADirectoryError)):
        # makedirs(exist_ok=True) below a file, or a path through a file
        reason = f"{reason} (a file where a folder is needed)"
    return f"{' -> '.join(paths)}: {reason}"


def main(argv: list[str] | None = None) -> int:
    from bvhtune.bvh.errors import EmbreeBuildError

    parser = build_parser(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (UserError, ValueError, FileNotFoundError) as exc:
        print(f"bvhtune {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except EmbreeBuildError as exc:
        # a configuration Embree refuses (e.g. maxDepth too small for the mesh): the
        # user's input, so a message naming Embree's reason and the configuration
        print(f"bvhtune {args.command}: error: Embree could not build the BVH: "
              f"{exc.embree_message}; configuration {_configuration(exc, args)}",
              file=sys.stderr)
        return 2
    except OSError as exc:
        # --out under a file, in a read-only folder, ...: name the path, no traceback
        print(f"bvhtune {args.command}: error: {_file_error(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
