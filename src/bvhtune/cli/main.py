"""The ``bvhtune`` command line.  Each stage registers its own sub-commands.

Every sub-command module exposes ``register(subparsers)``; it adds its parsers and sets
``func`` to a callable taking the parsed namespace and returning an exit code.  Errors a
user can fix (bad files, fields or parameters) are reported on stderr with a non-zero exit.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: sub-command modules, in the order of the data flow
COMMAND_MODULES = (
    "bvhtune.cli.bvh_commands",
    "bvhtune.cli.scene_commands",
    "bvhtune.cli.render_commands",
    "bvhtune.cli.tune_commands",
    "bvhtune.cli.evaluate_commands",
    "bvhtune.cli.confirm_commands",
    "bvhtune.cli.plot_commands",
    "bvhtune.cli.tradeoff_commands",
    "bvhtune.cli.sensitivity_commands",
)


class UserError(Exception):
    """An error caused by input the user can fix; printed without a traceback."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bvhtune",
        description="Hybrid online autotuning of Embree BVH parameters (EGPGV 2019 reproduction)",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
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

    parser = build_parser()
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
