"""argparse value types shared by the sub-commands: each names what it expected."""

from __future__ import annotations

import argparse
import math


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
