"""Run logs: one MCAP file per job (config, metrics, events, 3D scenes) that opens in Foxglove.

Every message is JSON with a ``jsonschema`` schema record; 3D content uses Foxglove's well-known
schemas (``foxglove.FrameTransform``, ``foxglove.PointCloud``, ``foxglove.SceneUpdate``). Times are
nanoseconds since the Unix epoch. A log is written to ``<name>.partial`` and renamed to ``<name>``
on close, so a killed job leaves only a ``.partial`` file and never a half file under a finished
log's name. Events, and metrics at least every few seconds, reach the disk as they are written, so
``read_run(path, partial=True)`` reads a killed job's log up to its last flush.
"""

from __future__ import annotations

import base64
import dataclasses
import datetime
import enum
import importlib.metadata as md
import io
import json
import math
import os
import platform
import re
import threading
import time
import traceback
import zlib
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import numpy as np
from mcap.exceptions import EndOfFile
from mcap.records import Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from ._errors import KinflowError
from ._so3 import matrix_to_quat_wxyz_np

ENV_RUNS = "KINFLOW_RUNS"
PARTIAL_SUFFIX = ".partial"
FLUSH_EVERY_S = 5.0  # metrics reach the disk at least this often (events at once)
PoseLike = Any  # (4, 4) T, ((3,) pos, (4,) quat_wxyz), or (3,) pos with identity rotation


class RunLogError(KinflowError, ValueError):
    """A run log cannot be read (truncated, corrupt or not MCAP)."""

    def __init__(self, path: str | Path, reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: cannot read run log: {reason}")


def default_runs_dir() -> Path:
    """Where CLI commands put run logs: ``$KINFLOW_RUNS`` or ``./runs``."""
    return Path(os.environ.get(ENV_RUNS) or "runs")


# ---------------------------------------------------------------- JSON and Foxglove conversions


def to_jsonable(obj: Any) -> Any:
    """Plain JSON data from configs, NumPy / JAX arrays and scalars; NaN and ±inf become None."""
    if obj is None or isinstance(obj, (bool, str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if hasattr(obj, "model_dump"):
        return to_jsonable(obj.model_dump())
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [
            to_jsonable(v)
            for v in (sorted(obj, key=str) if isinstance(obj, (set, frozenset)) else obj)
        ]
    if isinstance(obj, enum.Enum):
        return to_jsonable(obj.value)
    if isinstance(obj, (Path, datetime.date)):
        return str(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj))
    if isinstance(obj, np.generic) or hasattr(obj, "__array__"):
        a = np.asarray(obj)
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            a = np.where(np.isfinite(a), a, None)
        return a.tolist()
    raise TypeError(f"RunLog: cannot JSON-serialise a value of type {type(obj).__name__}")


def _dumps(obj: Any) -> bytes:
    return json.dumps(to_jsonable(obj), allow_nan=False, separators=(",", ":")).encode()


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _xyz(v: Any) -> dict[str, float]:
    x, y, z = (float(c) for c in np.asarray(v, dtype=float).reshape(3))
    return {"x": x, "y": y, "z": z}


def quat_wxyz_to_foxglove(q_wxyz: Any) -> dict[str, float]:
    """Foxglove quaternion fields from a wxyz quaternion.

    Args:
        q_wxyz: (4,) quaternion, w first; normalised here.
    Returns:
        ``{"x", "y", "z", "w"}``.
    """
    q = np.asarray(q_wxyz, dtype=float).reshape(4)
    w, x, y, z = q / np.linalg.norm(q)
    return {"x": float(x), "y": float(y), "z": float(z), "w": float(w)}


def pose_to_foxglove(pose: PoseLike) -> dict[str, dict[str, float]]:
    """``foxglove.Pose`` from a transform.

    Args:
        pose: (4, 4) homogeneous T, a pair ((3,) position, (4,) quat_wxyz), or a (3,) position.
    Returns:
        ``{"position": {x, y, z}, "orientation": {x, y, z, w}}``.
    """
    if isinstance(pose, (tuple, list)) and len(pose) == 2:
        pos, q = pose
    else:
        a = np.asarray(pose, dtype=float)
        if a.shape == (4, 4):
            pos, q = a[:3, 3], matrix_to_quat_wxyz_np(a[:3, :3])
        elif a.shape == (3,):
            pos, q = a, (1.0, 0.0, 0.0, 0.0)
        else:
            raise ValueError(
                f"pose: expected (4, 4), (pos, quat_wxyz) or (3,), got shape {a.shape}"
            )
    return {"position": _xyz(pos), "orientation": quat_wxyz_to_foxglove(q)}


def _color(c: Sequence[float]) -> dict[str, float]:
    rgba = [float(v) for v in c] + [1.0] * (4 - len(c))
    if len(rgba) != 4:
        raise ValueError(f"color: expected 3 or 4 values in 0..1, got {len(c)}")
    return dict(zip("rgba", rgba))


# ---------------------------------------------------------------- JSON schemas (Foxglove's fields)


def _obj(title: str, _required: bool = True, **props: Any) -> dict[str, Any]:
    out = {"title": title, "type": "object", "properties": props}
    return out | {"required": list(props)} if _required else out


def _arr(items: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": items}


def _enum(title: str, names: Sequence[str]) -> dict[str, Any]:
    return {"title": title, "oneOf": [{"title": n, "const": i} for i, n in enumerate(names)]}


_NUM, _INT, _STR, _BOOL = ({"type": t} for t in ("number", "integer", "string", "boolean"))
_UINT = {"type": "integer", "minimum": 0}
_NSEC = {"type": "integer", "minimum": 0, "maximum": 999_999_999}
_ANY = {"type": "object"}
_TIME = _obj("time", False, sec=_UINT, nsec=_NSEC)
_DURATION = _obj("duration", False, sec=_INT, nsec=_NSEC)
_VEC3 = _obj("foxglove.Vector3", x=_NUM, y=_NUM, z=_NUM)
_POINT3 = _obj("foxglove.Point3", x=_NUM, y=_NUM, z=_NUM)
_QUAT = _obj("foxglove.Quaternion", x=_NUM, y=_NUM, z=_NUM, w=_NUM)
_POSE = _obj("foxglove.Pose", position=_VEC3, orientation=_QUAT)
_COLOR = _obj("foxglove.Color", r=_NUM, g=_NUM, b=_NUM, a=_NUM)
_NUMERIC = ["UNKNOWN", "UINT8", "INT8", "UINT16", "INT16", "UINT32", "INT32", "FLOAT32", "FLOAT64"]
_LINE = _enum("foxglove.LineType", ["LINE_STRIP", "LINE_LOOP", "LINE_LIST"])
_DELETION = _enum("foxglove.SceneEntityDeletionType", ["MATCHING_ID", "ALL"])
_FIELD = _obj(
    "foxglove.PackedElementField",
    name=_STR,
    offset=_UINT,
    type=_enum("foxglove.NumericType", _NUMERIC),
)
_PRIMITIVES = {
    "arrows": _obj(
        "foxglove.ArrowPrimitive",
        pose=_POSE,
        shaft_length=_NUM,
        shaft_diameter=_NUM,
        head_length=_NUM,
        head_diameter=_NUM,
        color=_COLOR,
    ),
    "cubes": _obj("foxglove.CubePrimitive", pose=_POSE, size=_VEC3, color=_COLOR),
    "spheres": _obj("foxglove.SpherePrimitive", pose=_POSE, size=_VEC3, color=_COLOR),
    "cylinders": _obj(
        "foxglove.CylinderPrimitive",
        pose=_POSE,
        size=_VEC3,
        bottom_scale=_NUM,
        top_scale=_NUM,
        color=_COLOR,
    ),
    "lines": _obj(
        "foxglove.LinePrimitive",
        type=_LINE,
        pose=_POSE,
        thickness=_NUM,
        scale_invariant=_BOOL,
        points=_arr(_POINT3),
        color=_COLOR,
        colors=_arr(_COLOR),
        indices=_arr(_UINT),
    ),
    "triangles": _obj(
        "foxglove.TriangleListPrimitive",
        pose=_POSE,
        points=_arr(_POINT3),
        color=_COLOR,
        colors=_arr(_COLOR),
        indices=_arr(_UINT),
    ),
    "texts": _obj(
        "foxglove.TextPrimitive",
        pose=_POSE,
        billboard=_BOOL,
        font_size=_NUM,
        scale_invariant=_BOOL,
        color=_COLOR,
        text=_STR,
    ),
    "models": _obj(
        "foxglove.ModelPrimitive",
        pose=_POSE,
        scale=_VEC3,
        color=_COLOR,
        override_color=_BOOL,
        url=_STR,
        media_type=_STR,
        data={"type": "string", "contentEncoding": "base64"},
    ),
}
_KEYVALUE = _obj("foxglove.KeyValuePair", key=_STR, value=_STR)
_ENTITY = _obj(
    "foxglove.SceneEntity",
    timestamp=_TIME,
    frame_id=_STR,
    id=_STR,
    lifetime=_DURATION,
    frame_locked=_BOOL,
    metadata=_arr(_KEYVALUE),
    **{k: _arr(v) for k, v in _PRIMITIVES.items()},
)
_SCHEMA_LIST = [
    _obj(
        "foxglove.FrameTransform",
        timestamp=_TIME,
        parent_frame_id=_STR,
        child_frame_id=_STR,
        translation=_VEC3,
        rotation=_QUAT,
    ),
    _obj(
        "foxglove.PointCloud",
        timestamp=_TIME,
        frame_id=_STR,
        pose=_POSE,
        point_stride=_UINT,
        fields=_arr(_FIELD),
        data={"type": "string", "contentEncoding": "base64"},
    ),
    _obj(
        "foxglove.SceneUpdate",
        deletions=_arr(
            _obj("foxglove.SceneEntityDeletion", timestamp=_TIME, type=_DELETION, id=_STR)
        ),
        entities=_arr(_ENTITY),
    ),
    _obj("kinflow.RunConfig", False),
    _obj("kinflow.Metrics", step=_INT, wall_time_ns=_INT, values=_ANY),
    _obj("kinflow.Event", kind=_STR, message=_STR, wall_time_ns=_INT, fields=_ANY),
]
SCHEMAS: dict[str, dict[str, Any]] = {s["title"]: s for s in _SCHEMA_LIST}
_UINT8, _FLOAT32 = _NUMERIC.index("UINT8"), _NUMERIC.index("FLOAT32")
_RGBA = ("red", "green", "blue", "alpha")
_CLOUD_DTYPE = np.dtype([(n, "<f4") for n in "xyz"] + [(n, "u1") for n in _RGBA])


# ---------------------------------------------------------------- scene entities


@dataclasses.dataclass(frozen=True)
class ScenePrimitive:
    """One Foxglove primitive; ``kind`` is its SceneEntity list (cubes, spheres, lines, ...)."""

    kind: str
    data: dict[str, Any]

    @classmethod
    def box(
        cls, pose: PoseLike, size: Sequence[float], color: Sequence[float] = (0.6, 0.6, 0.6, 1.0)
    ) -> ScenePrimitive:
        """A box centred at ``pose``, edge lengths ``size`` (3,), rgb(a) ``color`` in 0..1."""
        return cls(
            "cubes", {"pose": pose_to_foxglove(pose), "size": _xyz(size), "color": _color(color)}
        )

    @classmethod
    def sphere(
        cls, center: Sequence[float], radius: float, color: Sequence[float] = (0.2, 0.5, 1.0, 1.0)
    ) -> ScenePrimitive:
        """A sphere at ``center`` (3,)."""
        d = 2.0 * float(radius)
        return cls(
            "spheres",
            {"pose": pose_to_foxglove(center), "size": _xyz((d, d, d)), "color": _color(color)},
        )

    @classmethod
    def cylinder(
        cls,
        pose: PoseLike,
        radius: float,
        height: float,
        color: Sequence[float] = (0.6, 0.6, 0.6, 1.0),
    ) -> ScenePrimitive:
        """A cylinder centred at ``pose`` with its axis along the pose's z."""
        d = 2.0 * float(radius)
        return cls(
            "cylinders",
            {
                "pose": pose_to_foxglove(pose),
                "size": _xyz((d, d, height)),
                "bottom_scale": 1.0,
                "top_scale": 1.0,
                "color": _color(color),
            },
        )

    @classmethod
    def arrow(
        cls,
        tail: Sequence[float],
        head: Sequence[float],
        color: Sequence[float] = (1.0, 0.3, 0.1, 1.0),
        shaft_diameter: float | None = None,
    ) -> ScenePrimitive:
        """An arrow from ``tail`` (3,) to ``head`` (3,); shaft diameter 5 % of length by default."""
        t, h = np.asarray(tail, dtype=float), np.asarray(head, dtype=float)
        length = float(np.linalg.norm(h - t))
        d = (h - t) / length if length > 0 else np.array([1.0, 0.0, 0.0])
        q = np.array([1.0 + d[0], 0.0, -d[2], d[1]])  # shortest rotation taking +x onto d
        q = q if np.linalg.norm(q) > 1e-9 else np.array([0.0, 0.0, 0.0, 1.0])
        sd = 0.05 * length if shaft_diameter is None else float(shaft_diameter)
        head_len = min(0.3 * length, 4.0 * sd) if length > 0 else 0.0
        return cls(
            "arrows",
            {
                "pose": pose_to_foxglove((t, q)),
                "shaft_length": length - head_len,
                "shaft_diameter": sd,
                "head_length": head_len,
                "head_diameter": 2.0 * sd,
                "color": _color(color),
            },
        )

    @classmethod
    def text(
        cls,
        position: Sequence[float],
        text: str,
        font_size: float = 14.0,
        color: Sequence[float] = (1.0, 1.0, 1.0, 1.0),
    ) -> ScenePrimitive:
        """A camera-facing label at ``position`` (3,); ``font_size`` in screen pixels."""
        return cls(
            "texts",
            {
                "pose": pose_to_foxglove(position),
                "billboard": True,
                "font_size": float(font_size),
                "scale_invariant": True,
                "color": _color(color),
                "text": str(text),
            },
        )

    @classmethod
    def line_strip(
        cls,
        points: Any,
        color: Sequence[float] = (0.1, 0.8, 0.2, 1.0),
        thickness: float = 0.002,
        loop: bool = False,
    ) -> ScenePrimitive:
        """A polyline through ``points`` (N, 3), closed when ``loop``; thickness in metres."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        return cls(
            "lines",
            {
                "type": 1 if loop else 0,
                "pose": pose_to_foxglove(np.zeros(3)),
                "thickness": float(thickness),
                "scale_invariant": False,
                "points": [_xyz(p) for p in pts],
                "color": _color(color),
                "colors": [],
                "indices": [],
            },
        )


@dataclasses.dataclass(frozen=True)
class SceneEntity:
    """A named group of primitives in one frame; a later entity with the same id replaces it."""

    id: str
    primitives: Sequence[ScenePrimitive]
    frame_id: str = "world"
    lifetime_ns: int = 0  # 0: until replaced
    frame_locked: bool = False
    metadata: Mapping[str, Any] = dataclasses.field(default_factory=dict)  # shown as strings

    def to_foxglove(self, timestamp_ns: int) -> dict[str, Any]:
        """The ``foxglove.SceneEntity`` JSON of this entity stamped at ``timestamp_ns``."""
        out: dict[str, Any] = {
            "timestamp": _stamp(timestamp_ns),
            "frame_id": self.frame_id,
            "id": self.id,
            "lifetime": _stamp(self.lifetime_ns),
            "frame_locked": self.frame_locked,
            "metadata": [{"key": str(k), "value": str(v)} for k, v in self.metadata.items()],
            **{k: [] for k in _PRIMITIVES},
        }
        for p in self.primitives:
            out[p.kind].append(p.data)
        return out


# ---------------------------------------------------------------- writer


def _kinflow_versions() -> dict[str, str]:
    out = {}
    for dist in md.distributions():
        name = (dist.metadata["Name"] or "").lower().replace("_", "-")
        if name == "kinflow" or name.startswith("kinflow-"):
            out[name] = dist.version
    return dict(sorted(out.items()))


class RunLog:
    """An MCAP run log being written; a context manager, safe to call from several threads.

    Written to ``<path>.partial`` and renamed to ``path`` on close. An exception inside ``with``
    is logged as an ``error`` event and the log is still closed and kept (status ``error``);
    a killed process leaves the ``.partial`` file.

    Args:
        path: the final ``.mcap`` file.
        command: the job that writes the log, e.g. ``datagen``.
        config: the resolved job config (dict or pydantic model), written once to ``/run/config``.
    """

    def __init__(self, path: str | Path, command: str, config: Any = None):
        config_json = to_jsonable({} if config is None else config)
        self.path = Path(path)
        self.partial_path = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        self.command = command
        self._lock = threading.Lock()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.partial_path, "wb")  # noqa: SIM115 - held open until close()
        self._writer: Writer | None = Writer(self._stream, enable_data_crcs=True)
        self._writer.start(profile="", library="kinflow")
        self.start_ns = time.time_ns()
        self._flushed_ns = self.start_ns
        meta = {
            "command": command,
            "kinflow_versions": json.dumps(_kinflow_versions()),
            "python": platform.python_version(),
            "platform": platform.platform(),
            "start_time": datetime.datetime.fromtimestamp(
                self.start_ns / 1e9, datetime.UTC
            ).isoformat(),
            "start_time_ns": str(self.start_ns),
            "config_type": f"{type(config).__module__}.{type(config).__qualname__}",
        }
        with self._lock:
            self._writer.add_metadata("kinflow.run", meta)
        self._write("/run/config", "kinflow.RunConfig", config_json, self.start_ns, flush=True)

    @classmethod
    def create(cls, target: str | Path | None, command: str, config: Any = None) -> RunLog:
        """Open a run log at a file, or at ``<command>-YYYYmmdd-HHMMSS.mcap`` in a directory.

        Args:
            target: a ``.mcap`` path, a directory, or None for :func:`default_runs_dir`.
            command: the job name (also the file-name prefix).
            config: the resolved job config (dict or pydantic model).
        Returns:
            The open :class:`RunLog`.
        """
        target = default_runs_dir() if target is None else Path(target)
        if target.suffix == ".mcap" and not target.is_dir():
            return cls(target, command, config)
        prefix = re.sub(r"[^A-Za-z0-9_.-]+", "-", command).strip("-") or "run"
        stem = f"{prefix}-{time.strftime('%Y%m%d-%H%M%S')}"
        target.mkdir(parents=True, exist_ok=True)
        path, n = target / f"{stem}.mcap", 1
        while True:  # claim the name atomically: two jobs started in the same second get two logs
            if not path.exists():
                try:
                    os.close(os.open(path.with_name(path.name + PARTIAL_SUFFIX), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
                    break
                except FileExistsError:
                    pass
            path, n = target / f"{stem}-{n}.mcap", n + 1
        return cls(path, command, config)

    def _write(
        self,
        topic: str,
        schema: str,
        payload: Any,
        log_time_ns: int | None = None,
        flush: bool = False,
    ) -> None:
        data = _dumps(payload)
        with self._lock:
            if self._writer is None:
                raise ValueError(f"RunLog: {self.path} is closed; cannot write to {topic}")
            if topic not in self._channels:
                if schema not in self._schemas:
                    self._schemas[schema] = self._writer.register_schema(
                        schema, "jsonschema", json.dumps(SCHEMAS[schema]).encode()
                    )
                self._channels[topic] = (
                    self._writer.register_channel(topic, "json", self._schemas[schema]),
                    schema,
                )
            cid, registered = self._channels[topic]
            if registered != schema:
                raise ValueError(f"RunLog: topic {topic} carries {registered}, not {schema}")
            t = time.time_ns() if log_time_ns is None else int(log_time_ns)
            self._writer.add_message(cid, log_time=t, data=data, publish_time=t)
            now = time.time_ns()
            if flush or now - self._flushed_ns > FLUSH_EVERY_S * 1e9:
                self._writer.flush()  # closes the open chunk ...
                self._stream.flush()  # ... and hands it to the OS: a killed job keeps it
                self._flushed_ns = now

    def log_metrics(self, step: int, **values: Any) -> None:
        """Scalar (or array) metrics at ``step`` on ``/metrics``; NaN is stored as null."""
        now = time.time_ns()
        self._write(
            "/metrics",
            "kinflow.Metrics",
            {"step": int(step), "wall_time_ns": now, "values": values},
            now,
        )

    def event(self, kind: str, message: str = "", **fields: Any) -> None:
        """An event (``stage``, ``warning``, ``error``, ...) on ``/events``; flushed to disk."""
        now = time.time_ns()
        self._write(
            "/events",
            "kinflow.Event",
            {"kind": kind, "message": message, "wall_time_ns": now, "fields": fields},
            now,
            flush=True,
        )

    def frame_transform(
        self,
        parent: str,
        child: str,
        transform: PoseLike,
        timestamp_ns: int | None = None,
        topic: str = "/tf",
    ) -> None:
        """``T_parent_child`` as a ``foxglove.FrameTransform``.

        Args:
            parent: parent frame id.
            child: child frame id.
            transform: (4, 4) T_parent_child or ((3,) pos, (4,) quat_wxyz).
            timestamp_ns: message time; now when None.
            topic: the channel.
        """
        t = time.time_ns() if timestamp_ns is None else int(timestamp_ns)
        pose = pose_to_foxglove(transform)
        msg = {
            "timestamp": _stamp(t),
            "parent_frame_id": parent,
            "child_frame_id": child,
            "translation": pose["position"],
            "rotation": pose["orientation"],
        }
        self._write(topic, "foxglove.FrameTransform", msg, t)

    def point_cloud(
        self,
        topic: str,
        points: Any,
        colors: Any = None,
        frame_id: str = "world",
        timestamp_ns: int | None = None,
    ) -> None:
        """A ``foxglove.PointCloud``: float32 x, y, z (+ uint8 red, green, blue, alpha).

        Args:
            topic: the channel.
            points: (N, 3) positions in ``frame_id``.
            colors: optional (N, 3) or (N, 4) colours in 0..1.
            frame_id: frame of reference.
            timestamp_ns: message time; now when None.
        """
        p = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        fields = [{"name": n, "offset": 4 * i, "type": _FLOAT32} for i, n in enumerate("xyz")]
        if colors is None:
            buf = np.ascontiguousarray(p)
        else:
            c = np.asarray(colors, dtype=float)
            if c.shape not in ((len(p), 3), (len(p), 4)):
                raise ValueError(
                    f"point_cloud: colors must be ({len(p)}, 3) or ({len(p)}, 4), got {c.shape}"
                )
            c = np.concatenate([c, np.ones((len(p), 4 - c.shape[1]))], axis=1)
            buf = np.empty(len(p), _CLOUD_DTYPE)
            for i, n in enumerate("xyz"):
                buf[n] = p[:, i]
            for i, n in enumerate(_RGBA):
                buf[n] = np.round(np.clip(c[:, i], 0.0, 1.0) * 255).astype(np.uint8)
                fields.append({"name": n, "offset": 12 + i, "type": _UINT8})
        t = time.time_ns() if timestamp_ns is None else int(timestamp_ns)
        msg = {
            "timestamp": _stamp(t),
            "frame_id": frame_id,
            "pose": pose_to_foxglove(np.zeros(3)),
            "point_stride": buf.itemsize if colors is not None else 12,
            "fields": fields,
            "data": base64.b64encode(buf.tobytes()).decode("ascii"),
        }
        self._write(topic, "foxglove.PointCloud", msg, t)

    def scene_entities(
        self,
        topic: str,
        entities: Sequence[SceneEntity | Mapping[str, Any]],
        timestamp_ns: int | None = None,
        replace_all: bool = False,
    ) -> None:
        """A ``foxglove.SceneUpdate`` adding or replacing ``entities``.

        Args:
            topic: the channel.
            entities: SceneEntity objects or Foxglove ``SceneEntity`` JSON dicts.
            timestamp_ns: message time; now when None.
            replace_all: delete every earlier entity on ``topic`` first.
        """
        t = time.time_ns() if timestamp_ns is None else int(timestamp_ns)
        ents = [e.to_foxglove(t) if isinstance(e, SceneEntity) else dict(e) for e in entities]
        dels = [{"timestamp": _stamp(t), "type": 1, "id": ""}] if replace_all else []
        self._write(topic, "foxglove.SceneUpdate", {"deletions": dels, "entities": ents}, t)

    def close(self, status: str = "ok") -> None:
        """Finish the MCAP summary and rename the ``.partial`` file to :attr:`path`; idempotent."""
        with self._lock:
            if self._writer is None:
                return
            end = time.time_ns()
            self._writer.add_metadata(
                "kinflow.run_end",
                {
                    "status": status,
                    "end_time_ns": str(end),
                    "duration_s": f"{(end - self.start_ns) / 1e9:.3f}",
                },
            )
            self._writer.finish()
            self._writer = None
            self._stream.flush()
            os.fsync(self._stream.fileno())
            self._stream.close()
            os.replace(self.partial_path, self.path)

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is not None and self._writer is not None:
            self.event(
                "error",
                f"{exc_type.__name__}: {exc}",
                traceback="".join(traceback.format_exception(exc_type, exc, tb)),
            )
        self.close("ok" if exc is None else "error")


# ---------------------------------------------------------------- reader


@dataclasses.dataclass
class RunRecord:
    """A run log read back; messages are decoded JSON."""

    path: Path
    metadata: dict[str, Any]  # kinflow.run (+ kinflow.run_end) metadata; versions decoded
    topics: dict[str, str]  # topic -> schema name
    schemas: dict[str, dict[str, Any]] = dataclasses.field(repr=False)  # name -> JSON schema
    _messages: dict[str, list[tuple[int, Any]]] = dataclasses.field(repr=False)

    @property
    def config(self) -> dict[str, Any]:
        """The run config as logged."""
        return self._messages.get("/run/config", [(0, {})])[0][1]

    @property
    def metrics(self) -> list[dict[str, Any]]:
        """Every ``/metrics`` message: ``{"step", "wall_time_ns", "values": {...}}``."""
        return [m for _, m in self._messages.get("/metrics", [])]

    @property
    def events(self) -> list[dict[str, Any]]:
        """Every ``/events`` message: ``{"kind", "message", "wall_time_ns", "fields": {...}}``."""
        return [m for _, m in self._messages.get("/events", [])]

    def messages(self, topic: str) -> Iterator[Any]:
        """The decoded messages of ``topic`` in log-time order."""
        if topic not in self._messages:
            raise KeyError(f"{self.path}: no topic {topic!r}; topics: {sorted(self._messages)}")
        return (m for _, m in self._messages[topic])

    def metric(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """One metric's curve.

        Args:
            name: the keyword given to ``log_metrics``.
        Returns:
            steps (K,) int64 and values (K,) float64 (NaN where null).
        """
        rows = [(m["step"], m["values"][name]) for m in self.metrics if name in m["values"]]
        if not rows:
            names = sorted({k for m in self.metrics for k in m["values"]})
            raise KeyError(f"{self.path}: no metric {name!r}; metrics: {names}")
        steps, values = zip(*rows)
        return np.asarray(steps, dtype=np.int64), np.asarray(
            [np.nan if v is None else v for v in values], dtype=np.float64
        )


def decode_point_cloud(msg: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray | None]:
    """Points and colours of a ``foxglove.PointCloud`` JSON message written by :class:`RunLog`.

    Returns:
        points (N, 3) float32 and colours (N, 4) float in 0..1, or None without colour fields.
    """
    kinds = {_UINT8: "u1", _FLOAT32: "<f4", _NUMERIC.index("FLOAT64"): "<f8"}
    dt = np.dtype(
        {
            "names": [f["name"] for f in msg["fields"]],
            "formats": [kinds[f["type"]] for f in msg["fields"]],
            "offsets": [f["offset"] for f in msg["fields"]],
            "itemsize": msg["point_stride"],
        }
    )
    buf = np.frombuffer(base64.b64decode(msg["data"]), dtype=dt)
    pts = np.stack([buf[n] for n in "xyz"], axis=-1).astype(np.float32)
    if "red" not in dt.names:
        return pts, None
    cols = np.stack(
        [buf[n] if n in dt.names else np.full(len(buf), 255) for n in _RGBA],
        -1,
    )
    return pts, cols / 255.0 if dt["red"] == np.uint8 else cols.astype(float)


def _parse(raw: bytes, path: Path, partial: bool = False) -> RunRecord:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    meta: dict[str, dict[str, str]] = {}
    msgs: dict[str, list[tuple[int, Any]]] = {}
    footer = data_end = None
    records = StreamReader(io.BytesIO(raw), validate_crcs=True).records
    while True:
        try:
            rec = next(records)
        except StopIteration:
            break
        except EndOfFile:
            if not partial:
                raise
            break  # a killed job's log: everything up to its last flush
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
            msgs.setdefault(rec.topic, [])
        elif isinstance(rec, Message):
            msgs[channels[rec.channel_id].topic].append((rec.log_time, json.loads(rec.data)))
        elif isinstance(rec, Metadata):
            meta[rec.name] = dict(rec.metadata)
        elif isinstance(rec, DataEnd):
            data_end = rec
        elif isinstance(rec, Footer):
            footer = rec
    if data_end is None and not partial:  # RunLog always writes one; without it the data CRC went unchecked
        raise ValueError("no DataEnd record")
    if footer is not None and footer.summary_start and footer.summary_crc:
        crc = zlib.crc32(raw[footer.summary_start : len(raw) - 12])  # up to summary_crc + magic
        if crc != footer.summary_crc:
            raise ValueError(f"summary CRC mismatch ({crc:#x} != {footer.summary_crc:#x})")
    for m in msgs.values():
        m.sort(key=lambda x: x[0])
    metadata: dict[str, Any] = {**meta.get("kinflow.run", {}), **meta.get("kinflow.run_end", {})}
    if partial and "status" not in metadata:
        metadata["status"] = "unfinished"
    if "kinflow_versions" in metadata:
        metadata["kinflow_versions"] = json.loads(metadata["kinflow_versions"])
    topics = {c.topic: schemas[c.schema_id].name if c.schema_id else "" for c in channels.values()}
    named = {s.name: json.loads(s.data) for s in schemas.values() if s.encoding == "jsonschema"}
    return RunRecord(path, metadata, topics, named, msgs)


def read_run(path: str | Path, *, partial: bool | None = None) -> RunRecord:
    """Read a run log, checking its CRCs.

    Args:
        path: the ``.mcap`` file, or the ``.mcap.partial`` of a job that did not finish.
        partial: read a log without its end (status ``unfinished``: the records up to the last
            flush); default: when the name ends in ``.partial``.
    Returns:
        The :class:`RunRecord`.
    Raises:
        RunLogError: the file is missing, truncated, corrupt or not MCAP.
    """
    path = Path(path)
    if partial is None:
        partial = path.name.endswith(PARTIAL_SUFFIX)
    try:
        return _parse(path.read_bytes(), path, partial)
    except FileNotFoundError:
        raise RunLogError(path, "no such file") from None
    except EndOfFile as e:
        hint = " (a .partial log is left by a run that did not finish)"
        hint = hint if path.name.endswith(PARTIAL_SUFFIX) else ""
        raise RunLogError(path, f"the file ends early: truncated or never finished{hint}") from e
    except Exception as e:  # any failure on a damaged file becomes one clear error
        raise RunLogError(path, f"corrupt MCAP ({type(e).__name__}: {e})") from e
