"""The eleven Embree BVH build parameters of Table 1 (paper §3.2).

A :class:`BuildConfig` is one point of the tuning space.  Its field names are the paper's
names (Table 1), so traces, tables and figures use the same words as the paper.

Eight fields map one-to-one onto ``RTCBuildArguments`` (``include/embree4/rtcore_builder.h``);
the defaults are ``rtcDefaultBuildArguments()`` and Table 1's "Default Value" column.  The
three flags are realised as follows (see README, "The eleven parameters"):

* ``static``  -> ``buildFlags``: ``static=False`` passes ``RTC_BUILD_FLAG_DYNAMIC`` (the scene
  is rebuilt every frame), ``static=True`` passes ``RTC_BUILD_FLAG_NONE`` and additionally
  spends build time ordering every node's children by decreasing surface area (shadow rays
  try the largest child first).  Both lay the nodes out depth-first.
* ``compact`` -> leaf storage: ``True`` keeps leaves index-only (vertices gathered at hit
  time, less memory); ``False`` precomputes per-leaf triangle data (faster, more memory).
* ``robust``  -> intersection: ``True`` uses the watertight ray/triangle test, ``False``
  Möller–Trumbore; the box test is the same conservative float32 test in both (what exactly
  changes: the docstring of :mod:`bvhtune.bvh.traverse`).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any, Mapping

__all__ = [
    "BuildConfig",
    "PARAMETERS",
    "PARAMETER_NAMES",
    "ParameterSpec",
    "RECOMMENDED",
    "MAX_LEAF_SIZE_LIMIT",
]

#: Embree's Morton builder copies a leaf's primitives into a fixed array of this size
#: (RTC_BUILD_MAX_PRIMITIVES_PER_LEAF), so larger ``maxLeafSize`` values are refused.
MAX_LEAF_SIZE_LIMIT = 32


@dataclass(frozen=True)
class ParameterSpec:
    """Name, kind and allowed values of one Table 1 parameter.

    ``kind`` is ``"choice"`` (ordered discrete values in ``choices``), ``"int"`` (inclusive
    ``low``..``high``), ``"real"`` (closed interval) or ``"bool"``.
    """

    name: str
    kind: str
    default: Any
    low: float | None = None
    high: float | None = None
    choices: tuple | None = None
    description: str = ""

    def describe_range(self) -> str:
        if self.kind == "choice":
            return "one of " + ", ".join(str(c) for c in self.choices)
        if self.kind == "bool":
            return "true or false"
        if self.kind == "int":
            return f"an integer in [{int(self.low)}, {int(self.high)}]"
        return f"a real number in [{self.low:g}, {self.high:g}]"


PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("quality", "choice", 2, choices=(1, 2, 3),
                  description="1: Morton codes (RTC_BUILD_QUALITY_LOW), 2: binned SAH (MEDIUM), "
                              "3: binned SAH with spatial splits (HIGH)"),
    ParameterSpec("branchingFactor", "choice", 2, choices=(2, 4, 8),
                  description="maximum number of child nodes (maxBranchingFactor)"),
    ParameterSpec("maxDepth", "int", 32, low=1, high=64,
                  description="maximum depth of the BVH tree"),
    ParameterSpec("sahBlockSize", "choice", 1, choices=(1, 2, 4, 8, 16, 32),
                  description="primitives counted as one block by the SAH (Embree uses "
                              "floor(log2(.)), so only powers of two differ)"),
    ParameterSpec("minLeafSize", "int", 1, low=1, high=MAX_LEAF_SIZE_LIMIT,
                  description="minimum number of triangles per leaf"),
    ParameterSpec("maxLeafSize", "int", 32, low=1, high=MAX_LEAF_SIZE_LIMIT,
                  description="maximum number of triangles per leaf"),
    ParameterSpec("travcost", "real", 1.0, low=0.0, high=20.0,
                  description="SAH cost of a node traversal (traversalCost)"),
    ParameterSpec("intcost", "real", 1.0, low=0.0, high=20.0,
                  description="SAH cost of a triangle intersection (intersectionCost)"),
    ParameterSpec("static", "bool", False,
                  description="optimise for a static scene (buildFlags and node layout)"),
    ParameterSpec("compact", "bool", False,
                  description="index-only leaves (less memory) instead of precomputed triangles"),
    ParameterSpec("robust", "bool", False,
                  description="watertight triangle test (the box test is the same in both)"),
)

PARAMETER_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMETERS)
_SPECS = {p.name: p for p in PARAMETERS}


def _check(spec: ParameterSpec, value: Any) -> Any:
    """Return ``value`` coerced to the parameter's type, or raise a ValueError naming it."""
    def fail() -> None:
        raise ValueError(
            f"BVH parameter {spec.name!r} = {value!r} is invalid: must be {spec.describe_range()}"
        )

    if spec.kind == "bool":
        if isinstance(value, bool):
            return value
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value in (0, 1):
            return bool(value)
        fail()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail()
    if isinstance(value, float) and not math.isfinite(value):
        fail()
    if spec.kind == "real":
        v = float(value)
        if not (spec.low <= v <= spec.high):
            fail()
        return v
    # integer-valued kinds: accept 4.0 but not 4.5
    if float(value) != int(value):
        fail()
    v = int(value)
    if spec.kind == "choice":
        if v not in spec.choices:
            fail()
        return v
    if not (spec.low <= v <= spec.high):
        fail()
    return v


@dataclass(frozen=True)
class BuildConfig:
    """One Table 1 configuration; construction validates every field.

    Raises
    ------
    ValueError
        naming the parameter, the value and the allowed range, for any invalid field or
        when ``minLeafSize > maxLeafSize``.
    """

    quality: int = 2
    branchingFactor: int = 2
    maxDepth: int = 32
    sahBlockSize: int = 1
    minLeafSize: int = 1
    maxLeafSize: int = 32
    travcost: float = 1.0
    intcost: float = 1.0
    static: bool = False
    compact: bool = False
    robust: bool = False

    def __post_init__(self) -> None:
        for spec in PARAMETERS:
            object.__setattr__(self, spec.name, _check(spec, getattr(self, spec.name)))
        if self.minLeafSize > self.maxLeafSize:
            raise ValueError(
                f"BVH parameters 'minLeafSize' = {self.minLeafSize} and 'maxLeafSize' = "
                f"{self.maxLeafSize} are invalid: minLeafSize must be <= maxLeafSize"
            )

    # -- conversions -------------------------------------------------------------------
    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "BuildConfig":
        """Build from a mapping; unknown keys are an error, missing keys take Table 1 defaults."""
        unknown = sorted(set(values) - set(PARAMETER_NAMES))
        if unknown:
            raise ValueError(
                f"unknown BVH parameter(s) {unknown}; the parameters are {list(PARAMETER_NAMES)}"
            )
        return cls(**dict(values))

    @classmethod
    def from_json(cls, text: str) -> "BuildConfig":
        """Parse a JSON object (e.g. the ``--config`` option of the command line)."""
        try:
            values = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"BVH configuration is not valid JSON: {exc}") from None
        if not isinstance(values, dict):
            raise ValueError("BVH configuration JSON must be an object of Table 1 parameters")
        return cls.from_dict(values)

    def to_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in PARAMETER_NAMES}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=False)

    def replace(self, **changes: Any) -> "BuildConfig":
        return dataclasses.replace(self, **changes)

    @property
    def embree_quality(self) -> int:
        """RTCBuildQuality value: Table 1's 1/2/3 are LOW/MEDIUM/HIGH = 0/1/2."""
        return self.quality - 1

    @property
    def embree_build_flags(self) -> int:
        """RTCBuildFlags value: RTC_BUILD_FLAG_DYNAMIC (1) unless the scene is static."""
        return 0 if self.static else 1


#: Embree's recommended configuration (Table 1 defaults, ``rtcDefaultBuildArguments()``).
RECOMMENDED = BuildConfig()
