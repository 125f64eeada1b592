"""argparse value types shared by the sub-commands: each names what it expected."""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def _number(text: str, kind, expected: str):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {expected}, got {text!r}") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be {expected}, got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    value = _number(text, int, "a non-negative integer")
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}")
    return value


def positive_int(text: str) -> int:
    value = _number(text, int, "a positive integer")
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value


def probability(text: str) -> float:
    """A number in [0, 1] (e.g. ε of the hybrid tuner)."""
    value = _number(text, float, "a number in [0, 1]")
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1], got {text!r}")
    return value


def fraction(text: str) -> float:
    """A number in (0, 1] (e.g. a share of the training cameras)."""
    value = _number(text, float, "a number in (0, 1]")
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1], got {text!r}")
    return value


def detail(text: str):
    """``--detail``: a positive number or ``paper`` (each scene file's paper detail)."""
    if text == "paper":
        return text
    value = _number(text, float, "a positive number or 'paper'")
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number or 'paper', got {text!r}")
    return value


def positive_number(text: str) -> float:
    """A finite number > 0 (e.g. an exposure, an RBF width, a learning rate)."""
    value = _number(text, float, "a positive finite number")
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


def non_negative_number(text: str) -> float:
    """A finite number >= 0 (e.g. a decay)."""
    value = _number(text, float, "a finite number >= 0")
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def open_fraction(text: str) -> float:
    """A number strictly between 0 and 1 (e.g. the training share of the cameras)."""
    value = _number(text, float, "a number in (0, 1)")
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1), got {text!r}")
    return value


def index_list(text: str) -> list[int]:
    """Comma-separated non-negative integers, e.g. ``0,25,50,75`` (each once)."""
    parts = [part.strip() for part in text.split(",")]
    if not parts or any(not part for part in parts):
        raise argparse.ArgumentTypeError(f"must be comma-separated indices such as 0,25,50, got {text!r}")
    values = [non_negative_int(part) for part in parts]
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f"lists an index twice: {text!r}")
    return values


# -- options shared by several commands: one spelling each, the defaults from the settings
# dataclass and the estimators' get_params(), so each default is written once ----------
#: MeasurementSettings field -> (type, help) of its option --<field with dashes>
_MEASUREMENT_OPTIONS = {
    "width": (positive_int, "image width in pixels"),
    "height": (positive_int, "image height in pixels"),
    "max_bounces": (non_negative_int, "path length limit (§3.1: 3)"),
    "render_seed": (non_negative_int, "seed of the path tracer"),
    "repeats": (positive_int, "measurements per configuration (medians are used)"),
    "threads": (positive_int, "render threads (default: all)"),
}


def add_measurement_arguments(p, fields=tuple(_MEASUREMENT_OPTIONS), **defaults) -> None:
    """``--width --height --max-bounces --render-seed --repeats --threads`` (those of
    ``fields``), named and defaulted after :class:`bvhtune.tune.store.MeasurementSettings`;
    ``defaults`` overrides a default (a preview's larger image)."""
    from bvhtune.tune.store import MeasurementSettings

    base = MeasurementSettings()
    for name in fields:
        kind, text = _MEASUREMENT_OPTIONS[name]
        default = defaults.get(name, getattr(base, name))
        p.add_argument(f"--{name.replace('_', '-')}", type=kind, default=default,
                       help=f"{text} (default {default})")


#: RBFGreedyGQ parameter -> (option, type, help)
_RBF_OPTIONS = {
    "n_features": ("--rbf-features", positive_int, "RBF feature count (paper: 100)"),
    "width": ("--rbf-width", positive_number, "RBF width ω (paper: 1)"),
    "learning_rate": ("--learning-rate", positive_number, "Greedy-GQ step α"),
    "n_epochs": ("--epochs", positive_int, "passes over the training samples"),
    "decay": ("--decay", non_negative_number, "epoch e uses α / (1 + decay·e)"),
}


def add_drift_arguments(p, job: str | None = None) -> None:
    """``--drift``, ``--drift-repeats`` and ``--job`` of a timing job (issue 15); ``job``:
    the default name (None: the job's ``--writer``).  The workflow passes every timing job's
    own name (its benchmark file's), so the summary's drift and run-time tables agree."""
    p.add_argument("--drift", type=Path, default=None,
                   help="write the job's drift table here: the recommended configuration of "
                        "its first camera measured at its start and end, outside the cache "
                        "(bvhtune.tune.drift)")
    p.add_argument("--drift-repeats", type=positive_int, default=3,
                   help="repeats of each drift probe (default 3)")
    p.add_argument("--job", default=job,
                   help=f"the job's name in the drift table (default: "
                        f"{job if job is not None else '--writer'})")


def drift_sessions(args, objectives, camera_index, cameras=None):
    """The :class:`~bvhtune.tune.drift.DriftSessions` of a timing job given ``--drift``
    (:func:`add_drift_arguments`), else None: its session factory.  ``cameras(scene_name)``:
    the scene's camera list (default: ``--cameras``'s); ``camera_index`` as in
    DriftSessions.  The rows are named by ``--job``, else by ``--writer``."""
    if args.drift is None:
        return None
    from bvhtune.tune.drift import DriftSessions

    if cameras is None:
        from bvhtune.scene.cameras import read_cameras

        table = read_cameras(args.cameras)
        cameras = lambda _scene: table  # noqa: E731
    return DriftSessions(job=getattr(args, "job", None) or args.writer, cameras=cameras,
                         camera_index=camera_index, objectives=objectives,
                         repeats=args.drift_repeats)


def add_rbf_arguments(p) -> None:
    """The RBF model's options (§4.2) and ``--step`` (how the Greedy-GQ step is kept
    stable).  An option left out takes ``RBFGreedyGQ().get_params()``'s value, looked up
    by :func:`rbf_params` when the command runs: the estimators import scikit-learn
    (about 1 s), which building the parser of every other command must not pay."""
    g = p.add_argument_group("RBF model (§4.2)")
    for name, (option, kind, text) in _RBF_OPTIONS.items():
        g.add_argument(option, dest=f"rbf_{name}", type=kind, default=None,
                       help=f"{text} (default: RBFGreedyGQ's {name})")
    g.add_argument("--step", dest="rbf_step", default=None,
                   help="how the Greedy-GQ step is kept stable: normalised or bounded (default: "
                        "RBFGreedyGQ's; this reproduction's choice: the paper gives a constant α "
                        "and neither its value nor the passes)")


def rbf_params(args) -> dict:
    """The RBFGreedyGQ parameters of :func:`add_rbf_arguments`' options, the estimator's
    defaults filled in; a ``--step`` it does not know is reported by option."""
    from bvhtune.cli.main import UserError
    from bvhtune.predict.rbf import STEP_RULES, RBFGreedyGQ

    defaults = RBFGreedyGQ().get_params()
    params = {}
    for name in (*_RBF_OPTIONS, "step"):
        value = getattr(args, f"rbf_{name}")
        params[name] = defaults[name] if value is None else value
    if params["step"] not in STEP_RULES:
        raise UserError(f"--step: {params['step']!r} is not a step rule; the rules are "
                        f"{', '.join(STEP_RULES)}")
    return params


def add_ridge_argument(p) -> None:
    """``--ridge-alpha``; left out, the ridge oracle's own default (:func:`ridge_alpha`)."""
    p.add_argument("--ridge-alpha", type=positive_number, default=None,
                   help="regularisation of the ridge oracle (default: RidgeOracle's alpha)")


def ridge_alpha(args) -> float:
    """``--ridge-alpha``, or ``RidgeOracle().get_params()["alpha"]`` when it was left out."""
    if args.ridge_alpha is not None:
        return args.ridge_alpha
    from bvhtune.predict.rbf import RidgeOracle

    return RidgeOracle().get_params()["alpha"]


def add_trace_arguments(p) -> None:
    """``--traces FILE...``: the baseline trace files (the workflow names each, so its DAG
    is the data flow; a directory stands for every trace file below it)."""
    from pathlib import Path

    p.add_argument("--traces", required=True, nargs="+", type=Path, metavar="TRACE",
                   help="baseline trace files (camera_*.json), or directories holding them")


def default_cache(args):
    """--cache, or <traces>/cache when --traces is one directory."""
    if args.cache is not None:
        return args.cache
    if len(args.traces) == 1 and args.traces[0].is_dir():
        return args.traces[0] / "cache"
    from bvhtune.cli.main import UserError

    raise UserError("--cache is needed when --traces names trace files")
