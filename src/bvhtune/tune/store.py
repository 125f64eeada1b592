"""Measurement cache and trace files of the tuning stage (paper §4, §5.2.1).

§4: "Observed states, sampled configurations, and the performance feedback can be stored
in the tuning database to avoid sampling the same state-configuration pair twice."  Here
that database has two parts.

**The measurement cache** (:class:`MeasurementStore`) holds one measurement per
``(scene, camera, canonical configuration, measurement settings)``.  It is not keyed by
objective: a configuration measured while searching for one objective is reused by the
other, by later searches and by the prediction checks.  Infeasible configurations (Embree
refused to build them) are cached too, with Embree's message.  Layout::

    <cache dir>/
        segment-<writer>-<host>-<pid>-<random>.jsonl    one JSON object per line,
                                                        one file per writer

Each writer (process, snakemake job) appends only to its own segment, created on its
first measurement, and readers load all segments, so concurrent jobs never modify each
other's files.  Every line is written with one ``write`` and flushed, so a killed writer
leaves at most one incomplete last line; that line is skipped with a warning naming the
file (the measurement is simply redone), and the segment is repaired (cut back to its last
complete line) so the warning is not repeated on every later read.  A writer holds an
exclusive ``flock`` on its segment while it is open, and a reader repairs only a segment
it can lock, never one a live writer is still appending to.

Every line ends with a checksum of the rest of it::

    {"schema_version":2,...,"error":null,"checksum":"<16 hex digits>"}

the first 16 hex digits of the SHA-256 of the line's UTF-8 text with the checksum field
left out (``...,"error":null}``).  A line that is not UTF-8, not JSON, of another schema
version, or whose checksum does not match (e.g. digits altered by hand or by a disk) is an
error naming the file and line.  Lines of schema version 1 (written before the checksums)
are still read, unverified, with one warning per segment naming it.  When two segments
hold the same key, the first segment in name order wins, so reading is deterministic.

**Trace files** (:func:`write_trace`, :func:`read_trace`) hold one search for one camera
and objective (the rows of the tidy trace table, docs/ARCHITECTURE.md, plus what the table
leaves out: repeats, Nelder–Mead step, cache hits, tuner overhead).  They carry
:data:`SCHEMA_VERSION` and are written atomically (temp file + ``os.replace``), so a
trace file either holds a complete search or does not exist: an interrupted baseline
resumes at the first camera without one.  A trace file of another schema, a truncated or
malformed one is reported by file name (:class:`TraceFileError`), never half-read.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import re
import socket
import uuid
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, NamedTuple

from bvhtune.atomic import write_json_atomic as _write_json_atomic
from bvhtune.bvh.config import BuildConfig
from bvhtune.tune.space import canonicalise, config_key

__all__ = [
    "SCHEMA_VERSION",
    "CACHE_SCHEMA_VERSION",
    "MeasurementSettings",
    "MeasurementStore",
    "measuring_code_digest",
    "code_digest",
    "MEASURING_PACKAGES",
    "MEASURING_LIBRARIES",
    "CachedResult",
    "StoreError",
    "TraceFileError",
    "write_trace",
    "read_trace",
    "write_json_atomic",
    "iter_trace_files",
    "TRACE_KEYS",
]

#: Version of the trace-file layout (bump on any incompatible change).
SCHEMA_VERSION = 1
#: Version of a cache-segment line (2: with a checksum).
CACHE_SCHEMA_VERSION = 2
#: The version before the checksums; still read (unverified, with a warning).
LEGACY_CACHE_SCHEMA_VERSION = 1
#: The checksum field that ends every line of :data:`CACHE_SCHEMA_VERSION`.
_CHECKSUM_TAIL = re.compile(r',"checksum":"([0-9a-f]{16})"\}$')
#: The ``kind`` field of a trace file.
TRACE_KIND = "bvhtune-trace"

#: Measurement fields stored per cached measurement (those of ``Measurement``).
MEASUREMENT_FIELDS = (
    "build_s", "render_s", "build_repeats", "render_repeats",
    "node_visits", "triangle_tests", "rays",
)


class StoreError(ValueError):
    """A cache segment cannot be read (the message names the file and line)."""


class TraceFileError(ValueError):
    """A trace file has the wrong schema, is truncated or malformed (names the file)."""


@dataclass(frozen=True)
class MeasurementSettings:
    """Everything besides scene, camera and configuration that a measurement depends on.

    §5.2.1: "Each search iteration builds the acceleration structure and renders one spp."
    ``width``/``height``/``max_bounces``/``render_seed``/``threads`` are those of
    :class:`~bvhtune.render.session.RenderSession`, ``frame`` and ``repeats`` those of
    ``RenderSession.measure``; ``detail`` is the scene's level of detail
    (``load_scene(path, detail)``); ``inputs`` is a fingerprint of the scene's geometry
    and materials and of the camera table (:func:`bvhtune.tune.baseline.inputs_digest`), so
    that an edited scene or camera file never reuses old measurements; ``code`` is
    :func:`measuring_code_digest`, so that a measurement taken before an edit of the
    builder, the traversal or the renderer (or under other versions of the libraries they
    run on) is never served as one of the edited code.  Part of the cache key.
    """

    width: int = 128
    height: int = 128
    max_bounces: int = 3
    render_seed: int = 0
    frame: int = 0
    repeats: int = 1
    threads: int | None = None
    detail: Any = None
    inputs: str | None = None
    code: str | None = None

    def __post_init__(self) -> None:
        for name in ("width", "height", "repeats"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"measurement setting {name!r} must be a positive integer, got {value!r}")
        for name in ("max_bounces", "render_seed", "frame"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"measurement setting {name!r} must be an integer >= 0, got {value!r}")
        if self.threads is not None and (not isinstance(self.threads, int) or self.threads < 1):
            raise ValueError(f"measurement setting 'threads' must be a positive integer or None, got {self.threads!r}")

    def session(self, scene):
        """A :class:`~bvhtune.render.session.RenderSession` of ``scene`` with these settings
        (its constructor warms up the JIT, outside every timing)."""
        from bvhtune.render.session import RenderSession

        return RenderSession(scene, width=self.width, height=self.height,
                             max_bounces=self.max_bounces, seed=self.render_seed,
                             threads=self.threads)

    def to_dict(self) -> dict[str, Any]:
        return dict(self._dict)

    @functools.cached_property
    def _dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "MeasurementSettings":
        unknown = sorted(set(values) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"unknown measurement setting(s) {unknown}")
        return cls(**dict(values))

    def key(self) -> str:
        """A stable hash of the settings (the settings part of the cache key)."""
        return self._key

    @functools.cached_property
    def _key(self) -> str:
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


#: the subpackages of ``bvhtune`` whose code takes a measurement (the builder and its
#: flattening, the traversal kernels, the renderer and its session): an edit there changes
#: what a measurement is
MEASURING_PACKAGES = ("bvh", "render")
#: the libraries that code runs on
MEASURING_LIBRARIES = ("embreex", "numba", "llvmlite", "numpy")


@functools.lru_cache(maxsize=1)
def measuring_code_digest() -> str:
    """Fingerprint (hex, 16 characters) of the code that measures: the source files of
    :data:`MEASURING_PACKAGES` and the installed versions of :data:`MEASURING_LIBRARIES`.

    Stored in every measurement's settings (``MeasurementSettings.code``), so that the
    measurement cache never serves a time measured by other code: after an edit of a
    kernel, the tune jobs that Snakemake reruns for it measure again instead of replaying
    the cache (docs/running.md).  The files' contents count, not their dates, so a fresh
    clone of the same commit has the same fingerprint.
    """
    return code_digest(Path(__file__).resolve().parents[1])


def code_digest(package_dir: str | os.PathLike) -> str:
    """:func:`measuring_code_digest` of the package in ``package_dir`` (``src/bvhtune``)."""
    from importlib import metadata

    root = Path(package_dir)
    h = hashlib.sha256()
    for package in MEASURING_PACKAGES:
        for path in sorted((root / package).glob("*.py")):
            h.update(f"{package}/{path.name}\0".encode("utf-8"))
            h.update(path.read_bytes())
            h.update(b"\0")
    for library in MEASURING_LIBRARIES:
        try:
            version = metadata.version(library)
        except metadata.PackageNotFoundError:
            version = "not installed"
        h.update(f"{library}=={version}\0".encode("utf-8"))
    return h.hexdigest()[:16]


class CachedResult(NamedTuple):
    """A cached evaluation: the measurement fields (``None`` when infeasible)."""

    feasible: bool
    measurement: dict[str, Any] | None
    error: str | None


def _checksum(body: str) -> str:
    """The checksum of a cache line's text without its checksum field."""
    return hashlib.sha256(body.encode("utf-8")).hexdigest()[:16]


def _line_with_checksum(record: Mapping[str, Any]) -> str:
    """One cache line (with its newline): ``record`` as compact JSON, checksum last."""
    body = json.dumps(record, separators=(",", ":"), allow_nan=False)
    return f'{body[:-1]},"checksum":"{_checksum(body)}"}}\n'


def _lock(fh, blocking: bool) -> bool:
    """An exclusive flock on an open file (True when held; False: someone else holds it,
    or the platform has no flock, in which case nobody repairs segments)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return False
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
    except OSError:
        return False
    return True


def _measurement_fields(measurement: Any) -> dict[str, Any]:
    """The stored fields of a ``Measurement`` (or of a mapping with the same keys)."""
    get = measurement.get if isinstance(measurement, Mapping) else lambda n: getattr(measurement, n)
    out = {}
    for name in MEASUREMENT_FIELDS:
        value = get(name)
        if name.endswith("_repeats"):
            out[name] = [float(v) for v in value]
        elif name.endswith("_s"):
            out[name] = float(value)
        else:
            out[name] = int(value)
    return out


class MeasurementStore:
    """The measurement cache: an append-only directory of JSONL segments (see module doc).

    ``directory=None`` keeps the cache in memory only (one search, nothing written).
    ``writer`` is a readable prefix of this writer's segment name (e.g. the snakemake
    job); host, process id and a random suffix are always appended, so two writers (or a
    re-run of one job) never share a segment.
    """

    def __init__(self, directory: str | os.PathLike | None = None, writer: str = "tune") -> None:
        self.directory = None if directory is None else Path(directory)
        if not writer or any(c in writer for c in "/\\\n"):
            raise ValueError(f"cache writer name {writer!r} must be a non-empty file-name part")
        self.writer = f"{writer}-{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        self._entries: dict[tuple, CachedResult] = {}
        self._loaded_segments: set[str] = set()
        self._segment = None  # open file handle of our own segment
        if self.directory is not None:
            self.directory.mkdir(parents=True, exist_ok=True)
            self.refresh()

    # -- keys -------------------------------------------------------------------------
    @staticmethod
    def key(scene: str, camera: int, config: BuildConfig, settings: MeasurementSettings) -> tuple:
        return (str(scene), int(camera), config_key(config), settings.key())

    @property
    def segment_path(self) -> Path | None:
        if self.directory is None:
            return None
        return self.directory / f"segment-{self.writer}.jsonl"

    # -- reading ----------------------------------------------------------------------
    def refresh(self) -> int:
        """Load segments not loaded yet (e.g. written by other jobs); returns how many."""
        if self.directory is None:
            return 0
        new = 0
        for path in sorted(self.directory.glob("segment-*.jsonl")):
            if path.name in self._loaded_segments or path == self.segment_path:
                continue
            self._load_segment(path)
            self._loaded_segments.add(path.name)
            new += 1
        return new

    def _load_segment(self, path: Path) -> None:
        data = path.read_bytes()
        lines = data.split(b"\n")
        # data ends with "\n" when the last write completed: the final piece is then empty
        complete, tail = lines[:-1], lines[-1]
        if tail:
            repaired = self._repair_torn_tail(path, len(data) - len(tail))
            warnings.warn(
                f"{path}: the last line is incomplete (an interrupted writer); it is "
                f"ignored and that measurement will be taken again"
                + ("; the segment was cut back to its complete lines" if repaired else ""),
                RuntimeWarning, stacklevel=3,
            )
        legacy = 0
        for number, raw in enumerate(complete, start=1):
            where = f"{path}, line {number}"
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise StoreError(
                    f"{where}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at column "
                    f"{exc.start + 1}); the segment is damaged: delete it (its measurements "
                    f"will be taken again)"
                ) from None
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError as exc:
                raise StoreError(f"{where}: not a JSON object ({exc.msg})") from None
            legacy += self._add_record(record, where, line)
        if legacy:
            warnings.warn(
                f"{path}: {legacy} line(s) of cache schema_version "
                f"{LEGACY_CACHE_SCHEMA_VERSION}, written before cache lines had checksums; "
                f"they are used unverified (delete the segment to measure them again)",
                RuntimeWarning, stacklevel=3,
            )

    def _repair_torn_tail(self, path: Path, keep: int) -> bool:
        """Cut a segment back to its first ``keep`` bytes (its complete lines), if no
        live writer holds it; True when repaired."""
        try:
            with open(path, "r+b") as fh:
                if not _lock(fh, blocking=False):
                    return False  # a live writer: its line may still be being written
                data = fh.read()
                # re-read under the lock: only ever cut an incomplete last line
                if len(data) < keep or data[keep - 1:keep] not in (b"\n", b""):
                    return False
                if b"\n" in data[keep:]:
                    return False
                fh.truncate(keep)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError:
            return False  # e.g. a read-only cache: warn only
        return True

    def _add_record(self, record: Any, where: str, line: str) -> int:
        """Add one parsed line; returns 1 for an unverified legacy line, else 0."""
        if not isinstance(record, dict):
            raise StoreError(f"{where}: a cache record must be a JSON object")
        version = record.get("schema_version")
        if version not in (CACHE_SCHEMA_VERSION, LEGACY_CACHE_SCHEMA_VERSION):
            raise StoreError(
                f"{where}: cache schema_version {version!r}, this bvhtune reads "
                f"{CACHE_SCHEMA_VERSION} (and {LEGACY_CACHE_SCHEMA_VERSION}); use a fresh "
                f"cache directory"
            )
        if version == CACHE_SCHEMA_VERSION:
            match = _CHECKSUM_TAIL.search(line.rstrip("\r"))
            if match is None:
                raise StoreError(f"{where}: the line does not end with its checksum field")
            body = line[:match.start()] + "}"
            if _checksum(body) != match.group(1):
                raise StoreError(
                    f"{where}: checksum mismatch (the line was altered after it was "
                    f"written); delete the segment to measure its configurations again"
                )
        try:
            key = (record["scene"], int(record["camera"]), record["config_key"], record["settings_key"])
            feasible = bool(record["feasible"])
            measurement = None
            if feasible:
                measurement = {name: record["measurement"][name] for name in MEASUREMENT_FIELDS}
            result = CachedResult(feasible, measurement, record.get("error"))
        except (KeyError, TypeError, ValueError) as exc:
            raise StoreError(f"{where}: cache record is missing or has a bad field ({exc})") from None
        self._entries.setdefault(key, result)
        return int(version == LEGACY_CACHE_SCHEMA_VERSION)

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, scene: str, camera: int, config: BuildConfig,
            settings: MeasurementSettings) -> CachedResult | None:
        """The cached result for the canonical form of ``config``, or ``None``."""
        return self._entries.get(self.key(scene, camera, config, settings))

    # -- writing ----------------------------------------------------------------------
    def put(self, scene: str, camera: int, config: BuildConfig, settings: MeasurementSettings,
            measurement: Any = None, error: str | None = None) -> CachedResult:
        """Record a measurement (``measurement`` given) or an infeasible build (``error``).

        Appends one line to this writer's segment; an already cached key is kept as it
        is (the first measurement wins) and returned.
        """
        if (measurement is None) == (error is None):
            raise ValueError("put needs exactly one of measurement and error")
        key = self.key(scene, camera, config, settings)
        if key in self._entries:
            return self._entries[key]
        if measurement is not None:
            result = CachedResult(True, _measurement_fields(measurement), None)
        else:
            result = CachedResult(False, None, str(error))
        self._entries[key] = result
        if self.directory is not None:
            record = {
                "schema_version": CACHE_SCHEMA_VERSION,
                "scene": key[0], "camera": key[1],
                "config_key": key[2], "settings_key": key[3],
                "config": canonicalise(config).to_dict(),
                "settings": settings._dict,
                "feasible": result.feasible,
                "measurement": result.measurement,
                "error": result.error,
            }
            line = _line_with_checksum(record)
            if self._segment is None:
                # "x": never append to a segment some other writer owns; the lock tells
                # readers that this segment has a live writer (they never repair it)
                self._segment = open(self.segment_path, "x", encoding="utf-8")
                _lock(self._segment, blocking=True)
            self._segment.write(line)
            self._segment.flush()
        return result

    def close(self) -> None:
        if self._segment is not None:
            self._segment.close()
            self._segment = None

    def __enter__(self) -> "MeasurementStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


# -- trace files ----------------------------------------------------------------------------
def _json_safe(value: Any) -> Any:
    """NaN/inf -> None, recursively (JSON has no NaN; the tidy table reads None as NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def write_json_atomic(path: str | os.PathLike, document: Any) -> Path:
    """Write JSON to ``path`` atomically (temp file in the same directory + ``os.replace``)."""
    return _write_json_atomic(path, _json_safe(document))


TRACE_KEYS = ("schema_version", "kind", "scene", "camera", "objective", "run",
              "indicators", "recommended", "rows", "best")


def write_trace(path: str | os.PathLike, trace: Mapping[str, Any]) -> Path:
    """Write one camera's search (a mapping with :data:`TRACE_KEYS`) atomically."""
    document = {"schema_version": SCHEMA_VERSION, "kind": TRACE_KIND, **dict(trace)}
    missing = [k for k in TRACE_KEYS if k not in document]
    if missing:
        raise ValueError(f"trace for {path} is missing {missing}")
    return write_json_atomic(path, document)


def read_trace(path: str | os.PathLike) -> dict[str, Any]:
    """Read and validate a trace file; any problem is a :class:`TraceFileError` naming it."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise
    except (OSError, UnicodeDecodeError) as exc:
        raise TraceFileError(f"{path}: cannot read trace file ({exc})") from None
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise TraceFileError(
            f"{path}: truncated or malformed trace file ({exc.msg} at line {exc.lineno}); "
            f"delete it and run again to search that camera again (what the measurement "
            f"cache holds is replayed, not measured again)"
        ) from None
    if not isinstance(document, dict) or document.get("kind") != TRACE_KIND:
        raise TraceFileError(f"{path}: not a bvhtune trace file (kind must be {TRACE_KIND!r})")
    version = document.get("schema_version")
    if version != SCHEMA_VERSION:
        raise TraceFileError(
            f"{path}: trace schema_version {version!r}, this bvhtune reads {SCHEMA_VERSION}; "
            f"re-run the baseline for it"
        )
    missing = [k for k in TRACE_KEYS if k not in document]
    if missing:
        raise TraceFileError(f"{path}: trace file lacks {', '.join(missing)}")
    indicators = document["indicators"]
    if not isinstance(indicators, dict):
        raise TraceFileError(f"{path}: 'indicators' must be an object")
    for name, value in indicators.items():
        # NaN (or null, as NaN is written) would reach the predictors' training and fail
        # there without naming this file
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise TraceFileError(
                f"{path}: indicator {name!r} of camera {document.get('camera')!r} is "
                f"{value!r}, not a finite number"
            )
    rows = document["rows"]
    if not isinstance(rows, list):
        raise TraceFileError(f"{path}: 'rows' must be a list")
    iterations = document["run"].get("iterations") if isinstance(document["run"], dict) else None
    if iterations is not None and len(rows) != iterations:
        raise TraceFileError(
            f"{path}: holds {len(rows)} iterations, its run says {iterations} (incomplete)"
        )
    for i, row in enumerate(rows):
        if not isinstance(row, dict) or row.get("iteration") != i:
            raise TraceFileError(f"{path}: row {i} is not iteration {i}")
    return document


def iter_trace_files(sources: str | os.PathLike | Iterable[str | os.PathLike]) -> list[Path]:
    """The trace files of ``sources``: trace files as given, and every ``camera_*.json``
    below a directory among them, sorted by scene, objective and camera, without repeats.
    The workflow passes its tune jobs' chunk directories (declared outputs, so its DAG is
    the data flow).  Nothing found, or a source that does not exist, is a
    :class:`FileNotFoundError` naming it."""
    if isinstance(sources, (str, os.PathLike)):
        sources = [sources]
    found: set[Path] = set()
    for source in map(Path, sources):
        if source.is_dir():
            below = list(source.rglob("camera_*.json"))
            if not below:
                raise FileNotFoundError(f"no trace files (camera_*.json) below {source}")
            found.update(below)
        elif source.is_file():
            found.add(source)
        else:
            raise FileNotFoundError(f"trace file not found: {source}")
    if not found:
        raise FileNotFoundError("no trace files given")
    # by scene, objective and camera (the trace path's last three parts), whichever folder
    # holds them: a chunk directory's files sort as the same files under traces/ would
    return sorted(found, key=lambda p: (p.parts[-3:], p))
