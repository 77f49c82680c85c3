"""H5MD 1.1 trajectory files: particle frames, observables and contact snapshots.

Layout (read by outside tools, so the names are fixed):

- ``/h5md`` (attr ``version`` = [1, 1]) with ``author`` (attr ``name``) and ``creator``
  (attrs ``name``, ``version``); the scenario text is the root attribute ``scenario`` and
  also ``/parameters`` attr ``scenario``.
- ``/particles/all/box``: attrs ``dimension``, ``boundary`` ("periodic"/"none" per axis);
  datasets ``edges`` (D,) box lengths and ``lo`` (D,) lower corner.
- ``/particles/all/<name>`` and ``/observables/<name>``: H5MD time-dependent elements, a
  group with ``step`` (T,) int64, ``time`` (T,) float64 and ``value`` (T, ...) datasets,
  chunked and unlimited along the time axis.
- ``/contacts/frame_<6-digit index>``: one group per contact snapshot (attrs ``step``,
  ``time``) holding the given per-contact arrays.

Units are whatever the engine uses (SI: m, s, kg, N, Pa). The file is flushed after
every write so that a crashed run leaves a readable file.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import h5py
import numpy as np
from numpy.typing import ArrayLike

__all__ = ["H5MDWriter", "read_h5md", "summarize"]

PathLike = str | os.PathLike[str]

PARTICLE_FIELDS = ("position", "velocity", "angular_velocity", "radius", "id")

#: The ``create_dataset`` keywords of each compression name a writer accepts:
#: ``"none"``, or gzip (deflate, level 4) or LZF, each after the byte shuffle filter.
#: Every HDF5 reader (h5py, h5dump, ParaView's H5MD readers) decodes gzip; LZF needs
#: h5py's filter.
FILTERS: dict[str, dict[str, Any]] = {
    "none": {},
    "gzip": {"compression": "gzip", "compression_opts": 4, "shuffle": True},
    "lzf": {"compression": "lzf", "shuffle": True},
}
#: The compression names, in order.
COMPRESSION = tuple(FILTERS)


_STR = h5py.string_dtype("utf-8")


def _grainflow_version() -> str:
    try:
        from .. import __version__  # type: ignore[attr-defined]

        return str(__version__)
    except ImportError:
        pass
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("grainflow")
    except PackageNotFoundError:
        return "unknown"


def _as_stored(value: ArrayLike) -> np.ndarray:
    """Convert to the stored dtype: int64 for integers and booleans, float64 otherwise."""
    arr = np.asarray(value)
    # no copy when the array already has the stored dtype (a 1e6 frame with its contacts
    # spent about 1 s in copies)
    if arr.dtype.kind in "biu":
        return arr.astype(np.int64, copy=False)
    if arr.dtype.kind == "f":
        return arr.astype(np.float64, copy=False)
    raise ValueError(f"cannot store values of dtype {arr.dtype}")


def _attr_str(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


class _Element:
    """One H5MD time-dependent element (step, time, value) opened for appending."""

    def __init__(self, group: h5py.Group) -> None:
        self.group = group
        self.step = group["step"]
        self.time = group["time"]
        self.value = group["value"]
        # ``append`` grows value, then time, then step: a record interrupted by a crash
        # leaves ``step`` shortest, and the unfinished tail is dropped here.
        n = self.step.shape[0]
        for ds in (self.time, self.value):
            if ds.shape[0] > n:
                ds.resize(n, axis=0)

    @classmethod
    def create(
        cls, parent: h5py.Group, name: str, first: np.ndarray, filters: Mapping[str, Any]
    ) -> _Element:
        g = parent.create_group(name)
        g.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(1024,))
        g.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(1024,))
        shape = first.shape
        rows = max(1, min(1024, (1 << 20) // max(1, first.nbytes)))
        g.create_dataset(
            "value",
            shape=(0, *shape),
            dtype=first.dtype,
            maxshape=(None, *(s if s else None for s in shape)),
            chunks=(rows, *(max(1, s) for s in shape)),
            **filters,
        )
        return cls(g)

    @property
    def last_step(self) -> int | None:
        n = self.step.shape[0]
        return int(self.step[n - 1]) if n else None

    def check(self, name: str, value: np.ndarray, hint: str = "") -> None:
        if value.shape != self.value.shape[1:]:
            raise ValueError(
                f"{name}: shape {value.shape} differs from the stored {self.value.shape[1:]}{hint}"
            )

    def append(self, step: int, time: float, value: np.ndarray) -> None:
        n = self.step.shape[0]
        for ds, v in ((self.value, value), (self.time, time), (self.step, step)):
            ds.resize(n + 1, axis=0)
            ds[n] = v


class H5MDWriter:
    """Write a grainflow run to an H5MD 1.1 file.

    Args:
        path: file to write.
        dimension: spatial dimension D (2 or 3).
        box_lo, box_hi: (D,) box corners [m].
        periodic: one bool for all axes or D bools.
        scenario_text: the scenario file's text, stored verbatim.
        mode: "w" creates or truncates; "a" reopens an existing file and appends
            (a missing file is created). Metadata of an existing file are kept.
        author: value of ``/h5md/author`` attr ``name``.
        compression: ``"none"`` (default: the fastest frames), ``"gzip"`` or ``"lzf"``
            (``COMPRESSION``) for the per-particle values, the observables and the
            contact snapshots created by this writer (in mode "a", elements already in
            the file keep their filters). A frame of the 1e6 scaling bed: 88 MB in 0.29
            to 0.41 s uncompressed, 36.5 MB in 0.42 s with lzf, 21.8 MB in 1.1 s with
            gzip.

    Every write method refuses a step that is not larger than the last stored one for
    the same element (returning False): a resumed run re-writing a step is skipped.
    """

    def __init__(
        self,
        path: PathLike,
        *,
        dimension: int,
        box_lo: ArrayLike,
        box_hi: ArrayLike,
        periodic: bool | Sequence[bool],
        scenario_text: str = "",
        mode: str = "w",
        author: str = "grainflow",
        compression: str = "none",
    ) -> None:
        if compression not in COMPRESSION:
            raise ValueError(f"compression: {compression!r} is not one of {', '.join(COMPRESSION)}")
        self._filters = FILTERS[compression]
        if mode not in ("w", "a"):
            raise ValueError(f"mode must be 'w' or 'a', got {mode!r}")
        if dimension not in (2, 3):
            raise ValueError(f"dimension must be 2 or 3, got {dimension}")
        lo = np.asarray(box_lo, dtype=np.float64)
        hi = np.asarray(box_hi, dtype=np.float64)
        per = (
            [bool(periodic)] * dimension
            if isinstance(periodic, bool) or np.ndim(periodic) == 0
            else [bool(x) for x in periodic]  # type: ignore[union-attr]
        )
        if lo.shape != (dimension,) or hi.shape != (dimension,) or len(per) != dimension:
            raise ValueError(f"box_lo, box_hi and periodic need {dimension} entries each")
        if not np.all(hi > lo):
            raise ValueError("box_hi must exceed box_lo on every axis")
        self.path = Path(path)
        self.dimension = dimension
        self._particles: dict[str, _Element] = {}
        self._observables: dict[str, _Element] = {}
        self._contact_count = 0
        self._contact_last: int | None = None
        existing = mode == "a" and self.path.exists()
        self._file = h5py.File(self.path, "a" if existing else "w")
        try:
            if existing:
                self._open_existing()
            else:
                self._create(lo, hi, per, scenario_text, author)
        except Exception:
            self._file.close()
            raise
        self._file.flush()

    # -- setup ---------------------------------------------------------------------
    def _create(
        self, lo: np.ndarray, hi: np.ndarray, per: list[bool], scenario: str, author: str
    ) -> None:
        f = self._file
        h5md = f.create_group("h5md")
        h5md.attrs["version"] = np.array([1, 1], dtype=np.int32)
        h5md.create_group("author").attrs["name"] = author
        creator = h5md.create_group("creator")
        creator.attrs["name"] = "grainflow"
        creator.attrs["version"] = _grainflow_version()
        f.attrs["scenario"] = scenario
        f.create_group("parameters").attrs["scenario"] = scenario
        box = f.create_group("particles/all/box")
        box.attrs["dimension"] = np.int32(self.dimension)
        box.attrs["boundary"] = np.array(["periodic" if p else "none" for p in per], dtype=_STR)
        box.create_dataset("edges", data=hi - lo)
        box.create_dataset("lo", data=lo)
        f.create_group("observables")
        f.create_group("contacts")

    def _open_existing(self) -> None:
        f = self._file
        if "h5md" not in f or "particles/all/box" not in f:
            raise ValueError(f"{self.path} is not an H5MD file written by grainflow")
        stored = int(f["particles/all/box"].attrs["dimension"])
        if stored != self.dimension:
            raise ValueError(f"{self.path} holds a {stored}-D run, not {self.dimension}-D")
        part = f["particles/all"]
        self._particles = {k: _Element(part[k]) for k in part if k != "box"}
        obs = f.require_group("observables")
        self._observables = {k: _Element(obs[k]) for k in obs}
        contacts = f.require_group("contacts")
        for k in [k for k in contacts if "step" not in contacts[k].attrs]:
            del contacts[k]  # left unfinished by a crash
        frames = sorted((int(k.split("_", 1)[1]), k) for k in contacts if k.startswith("frame_"))
        self._contact_count = frames[-1][0] + 1 if frames else 0
        self._contact_last = int(contacts[frames[-1][1]].attrs["step"]) if frames else None

    # -- writing -------------------------------------------------------------------
    @property
    def n_particles(self) -> int | None:
        """Particle count N of the stored frames, None before the first frame."""
        el = self._particles.get("position")
        return None if el is None else int(el.value.shape[1])

    @property
    def last_step(self) -> int | None:
        """Step of the last stored particle frame, None when there is none."""
        el = self._particles.get("position")
        return None if el is None else el.last_step

    def write_frame(self, step: int, time: float, arrays: Mapping[str, ArrayLike]) -> bool:
        """Append one particle frame under ``/particles/all``.

        ``arrays`` holds ``position`` (N, D) [m] and usually ``velocity`` (N, D) [m/s],
        ``angular_velocity`` (N, 3) [rad/s], ``radius`` (N,) [m] and ``id`` (N,) int;
        any other per-particle array is stored likewise. Returns False (writing nothing)
        when ``step`` is not after the last stored frame. Raises ValueError when N or a
        shape changes between frames.
        """
        if "position" not in arrays:
            raise ValueError("write_frame needs a 'position' array")
        values = {k: _as_stored(v) for k, v in arrays.items()}
        n = values["position"].shape[0]
        for k, v in values.items():
            if v.ndim == 0 or v.shape[0] != n:
                raise ValueError(f"{k}: shape {v.shape} does not match N = {n} particles")
        last = self.last_step
        if last is not None and step <= last:
            return False
        for k, v in values.items():
            if k in self._particles:
                self._particles[k].check(k, v, " (the particle count N must stay constant)")
            elif k == "box" or "/" in k:
                raise ValueError(f"{k!r} is not a valid particle array name")
            elif self._particles and v.shape[0] != self.n_particles:
                raise ValueError(
                    f"{k}: {v.shape[0]} particles, stored frames have "
                    f"{self.n_particles} (N must stay constant)"
                )
        for k, v in values.items():
            el = self._particles.get(k)
            if el is None:
                el = self._particles[k] = _Element.create(
                    self._file["particles/all"], k, v, self._filters
                )
            el.append(int(step), float(time), v)
        self._file.flush()
        return True

    def write_observables(self, step: int, time: float, obs: Mapping[str, ArrayLike]) -> bool:
        """Append one record of every observable given, under ``/observables/<name>``.

        Values are scalars (stored (T,)), vectors (3,) or tensors (3, 3) (stored
        (T, 3) / (T, 3, 3)); integer values are stored as int64, others as float64.
        A key whose last stored step is >= ``step`` is skipped. Returns True when
        anything was written.
        """
        todo: list[tuple[str, np.ndarray]] = []
        for name, raw in obs.items():  # validate everything before writing anything
            if not name or "/" in name:
                raise ValueError(f"observable name {name!r} must be non-empty without '/'")
            value = _as_stored(raw)
            el = self._observables.get(name)
            if el is not None:
                el.check(name, value)
                last = el.last_step
                if last is not None and step <= last:
                    continue
                if el.value.dtype.kind == "i" and value.dtype.kind == "f":
                    if not np.all(value == np.round(value)):
                        raise ValueError(
                            f"observable {name!r} was stored as integer, "
                            f"got non-integer value {raw!r}"
                        )
                    value = value.astype(np.int64)
            todo.append((name, value))
        for name, value in todo:
            el = self._observables.get(name)
            if el is None:
                el = self._observables[name] = _Element.create(
                    self._file["observables"], name, value, self._filters
                )
            el.append(int(step), float(time), value)
        self._file.flush()
        return bool(todo)

    def write_contacts(self, step: int, time: float, contacts: Mapping[str, ArrayLike]) -> bool:
        """Store one contact snapshot as ``/contacts/frame_<index>`` (attrs step, time).

        Typical keys: ``i``, ``j`` (M,) int64 particle ids (j = -1-k for wall k),
        ``point``, ``normal``, ``force_normal``, ``force_tangential``, ``branch`` (M, 3)
        [m, -, N, N, m] and ``overlap`` (M,) [m]; every array given is stored, and all
        must have the same first dimension M. Returns False when ``step`` is not after
        the last stored snapshot.
        """
        values = {k: _as_stored(v) for k, v in contacts.items()}
        sizes = {v.shape[0] if v.ndim else -1 for v in values.values()}
        if len(sizes) > 1 or -1 in sizes:
            raise ValueError(f"contact arrays need one common first dimension, got {sizes}")
        if self._contact_last is not None and step <= self._contact_last:
            return False
        g = self._file["contacts"].create_group(f"frame_{self._contact_count:06d}")
        for k, v in values.items():
            # an empty array cannot be chunked, so it is stored as it is
            g.create_dataset(k, data=v, **(self._filters if v.size else {}))
        g.attrs["time"] = np.float64(time)
        g.attrs["step"] = np.int64(step)  # last: a frame without it is unfinished
        self._contact_count += 1
        self._contact_last = int(step)
        self._file.flush()
        return True

    def flush(self) -> None:
        """Flush buffered data to disk."""
        self._file.flush()

    def close(self) -> None:
        """Flush and close the file (safe to call twice)."""
        if self._file.id.valid:
            self._file.flush()
            self._file.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _read_element(g: h5py.Group) -> dict[str, np.ndarray]:
    return {"step": g["step"][()], "time": g["time"][()], "value": g["value"][()]}


def read_h5md(path: PathLike, *, contacts: bool = False) -> dict[str, Any]:
    """Read a grainflow H5MD file into numpy arrays.

    Returns a dict with ``scenario`` (str), ``dimension``, ``boundary`` (list of str),
    ``box_lo``/``box_hi`` (D,), ``step`` (T,) and ``time`` (T,) of the particle frames,
    one entry per particle element (``position`` (T, N, D), ``radius`` (T, N), ...),
    ``observables`` {name: value (T, ...)}, ``observable_steps`` and ``observable_times``
    {name: (T,)}, and with ``contacts=True`` a list ``contacts`` of dicts (``step``,
    ``time`` and the stored arrays), in frame order.
    """
    with h5py.File(path, "r") as f:
        box = f["particles/all/box"]
        lo = box["lo"][()]
        out: dict[str, Any] = {
            "scenario": _attr_str(f.attrs.get("scenario", "")),
            "dimension": int(box.attrs["dimension"]),
            "boundary": [_attr_str(b) for b in box.attrs["boundary"]],
            "box_lo": lo,
            "box_hi": lo + box["edges"][()],
            "step": np.zeros(0, dtype=np.int64),
            "time": np.zeros(0),
        }
        for name, g in f["particles/all"].items():
            if name == "box":
                continue
            el = _read_element(g)
            out[name] = el["value"]
            if name == "position":
                out["step"], out["time"] = el["step"], el["time"]
        out["observables"], out["observable_steps"], out["observable_times"] = {}, {}, {}
        for name, g in f.get("observables", {}).items():
            el = _read_element(g)
            out["observables"][name] = el["value"]
            out["observable_steps"][name] = el["step"]
            out["observable_times"][name] = el["time"]
        if contacts:
            frames = []
            group = f.get("contacts", {})
            for key in sorted(group, key=lambda k: int(k.split("_", 1)[1])):
                g = group[key]
                rec: dict[str, Any] = {"step": int(g.attrs["step"]), "time": float(g.attrs["time"])}
                rec.update({k: g[k][()] for k in g})
                frames.append(rec)
            out["contacts"] = frames
    return out


def _fmt_value(v: np.ndarray) -> str:
    if v.ndim == 0:
        return f"{v.item():.6g}"
    return np.array2string(v, precision=4, separator=", ", max_line_width=10**6).replace("\n", "")


def summarize(path: PathLike) -> str:
    """Return a human-readable multi-line summary of an H5MD run file.

    Lists the creator, box, number of frames and particles, step and time span, the
    contact snapshots, the last value of every observable and the scenario's size.
    """
    lines = [f"file: {path}"]
    with h5py.File(path, "r") as f:
        creator = f["h5md/creator"].attrs if "h5md/creator" in f else {}
        version = ".".join(str(int(v)) for v in f["h5md"].attrs.get("version", []))
        lines.append(
            f"creator: {_attr_str(creator.get('name', '?'))} "
            f"{_attr_str(creator.get('version', '?'))} (H5MD {version})"
        )
        box = f["particles/all/box"]
        lo = box["lo"][()]
        hi = lo + box["edges"][()]
        bnd = ", ".join(_attr_str(b) for b in box.attrs["boundary"])
        lines.append(
            f"box: {int(box.attrs['dimension'])}-D, lo {lo.tolist()}, hi {hi.tolist()}"
            f", boundary [{bnd}]"
        )
        pos = f.get("particles/all/position")
        if pos is None or pos["step"].shape[0] == 0:
            lines.append("frames: 0")
        else:
            steps, times = pos["step"], pos["time"]
            t = steps.shape[0]
            lines.append(f"frames: {t}, particles: {pos['value'].shape[1]}")
            lines.append(
                f"steps: {int(steps[0])} .. {int(steps[t - 1])}, "
                f"time: {float(times[0]):.6g} .. {float(times[t - 1]):.6g} s"
            )
        fields = [k for k in f["particles/all"] if k != "box"]
        lines.append(f"particle fields: {', '.join(fields) if fields else '-'}")
        contacts = f.get("contacts", {})
        if len(contacts):
            last = contacts[max(contacts, key=lambda k: int(k.split("_", 1)[1]))]
            m = next((last[k].shape[0] for k in last), 0)
            lines.append(
                f"contact snapshots: {len(contacts)}, last at step "
                f"{int(last.attrs['step'])} with {m} contacts"
            )
        obs = f.get("observables", {})
        if len(obs):
            lines.append(f"observables ({len(obs)}), last values:")
            for name in obs:
                g = obs[name]
                n = g["step"].shape[0]
                if n:
                    lines.append(
                        f"  {name} = {_fmt_value(g['value'][n - 1])}"
                        f"  (step {int(g['step'][n - 1])}, {n} records)"
                    )
        scenario = _attr_str(f.attrs.get("scenario", ""))
        lines.append(
            f"scenario: {len(scenario.splitlines())} lines" if scenario else "scenario: (none)"
        )
    return "\n".join(lines)
