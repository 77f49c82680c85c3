"""VTK XML output for ParaView: one ``.vtu`` per frame plus a ``.pvd`` time series.

Each ``.vtu`` is an UnstructuredGrid with one VTK_VERTEX cell per particle, the particle
positions as points and every per-particle array as point data, written inline as
base64 binary (little endian, UInt64 block headers, no compression). The field data
carry ``TimeValue`` and ``step``. The ``.pvd`` collection is rewritten (atomically) after
every frame, so the series on disk is always complete and valid.
"""

from __future__ import annotations

import base64
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["VTKSeriesWriter", "read_pvd", "read_vtu"]

PathLike = str | os.PathLike[str]

_VTK_VERTEX = 1
_TO_VTK: dict[np.dtype, str] = {
    np.dtype("<f8"): "Float64",
    np.dtype("<f4"): "Float32",
    np.dtype("<i8"): "Int64",
    np.dtype("<i4"): "Int32",
    np.dtype("<u1"): "UInt8",
    np.dtype("<i1"): "Int8",
    np.dtype("<u4"): "UInt32",
    np.dtype("<u8"): "UInt64",
    np.dtype("<i2"): "Int16",
    np.dtype("<u2"): "UInt16",
}
_FROM_VTK: dict[str, np.dtype] = {v: k for k, v in _TO_VTK.items()}
_HEADER: dict[str, np.dtype] = {"UInt32": np.dtype("<u4"), "UInt64": np.dtype("<u8")}


def _vtk_array(values: np.ndarray) -> np.ndarray:
    """Little-endian copy in a VTK type: bool -> UInt8, ints -> Int64, floats as given."""
    if values.dtype.kind == "b":
        return values.astype("<u1")
    if values.dtype.kind in "iu":
        return values.astype("<i8")
    if values.dtype.kind == "f":
        return values.astype("<f4" if values.dtype.itemsize == 4 else "<f8")
    raise ValueError(f"cannot write arrays of dtype {values.dtype} to VTK")


def _data_array(parent: ET.Element, name: str, values: np.ndarray, ncomp: int) -> None:
    arr = _vtk_array(values)
    attrs = {"type": _TO_VTK[arr.dtype], "Name": name, "format": "binary"}
    if ncomp > 1 or name == "Points":
        attrs["NumberOfComponents"] = str(ncomp)
    el = ET.SubElement(parent, "DataArray", attrs)
    raw = np.ascontiguousarray(arr).tobytes()
    el.text = base64.b64encode(np.array([len(raw)], dtype="<u8").tobytes() + raw).decode()


class VTKSeriesWriter:
    """Write particle frames as ``<prefix>_<6-digit index>.vtu`` plus ``<prefix>.pvd``.

    Args:
        directory: output folder (created when missing).
        prefix: file name prefix.
        append: continue an existing ``<prefix>.pvd`` series (on resume): frame numbering
            goes on after its last file, and steps not after its last step are skipped.
            Without it a new series starts and the ``.pvd`` is replaced.
    """

    def __init__(
        self, directory: PathLike, prefix: str = "particles", *, append: bool = False
    ) -> None:
        self.directory = Path(directory)
        self.prefix = prefix
        self.directory.mkdir(parents=True, exist_ok=True)
        self._entries: list[tuple[float, str]] = []
        self._last_step: int | None = None
        if append and self.pvd_path.exists():
            self._entries = [(t, p.name) for t, p in read_pvd(self.pvd_path)]
            if self._entries:
                last = read_vtu(self.directory / self._entries[-1][1])
                self._last_step = last["step"]

    @property
    def pvd_path(self) -> Path:
        """Path of the ``.pvd`` collection file."""
        return self.directory / f"{self.prefix}.pvd"

    @property
    def frames(self) -> int:
        """Number of frames in the series."""
        return len(self._entries)

    def write(self, step: int, time: float, arrays: Mapping[str, ArrayLike]) -> Path | None:
        """Write one frame and rewrite the ``.pvd``; returns the ``.vtu`` path.

        ``arrays`` must hold ``position`` (N, 2 or 3) [m] (2-D positions get z = 0);
        every other array with first dimension N is written as point data: (N,) scalars
        such as ``radius`` [m] and ``id``, (N, k) vectors such as ``velocity`` [m/s] and
        ``angular_velocity`` [rad/s], (N, 3, 3) tensors (as 9 components). Returns None
        (writing nothing) when ``step`` is not after the last written step.
        """
        if "position" not in arrays:
            raise ValueError("VTKSeriesWriter.write needs a 'position' array")
        if self._last_step is not None and step <= self._last_step:
            return None
        pos = np.asarray(arrays["position"], dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] not in (2, 3):
            raise ValueError(f"position must have shape (N, 2) or (N, 3), got {pos.shape}")
        n = pos.shape[0]
        if pos.shape[1] == 2:
            pos = np.column_stack([pos, np.zeros(n)])
        point_data: list[tuple[str, np.ndarray, int]] = []
        for name, raw in arrays.items():
            if name == "position":
                continue
            v = np.asarray(raw)
            if v.ndim == 0 or v.shape[0] != n or v.ndim > 3:
                raise ValueError(f"{name}: shape {v.shape} is not per-particle (N = {n})")
            ncomp = int(np.prod(v.shape[1:])) if v.ndim > 1 else 1
            point_data.append((name, v.reshape(n, ncomp) if ncomp > 1 else v.reshape(n), ncomp))

        root = ET.Element(
            "VTKFile",
            {
                "type": "UnstructuredGrid",
                "version": "1.0",
                "byte_order": "LittleEndian",
                "header_type": "UInt64",
            },
        )
        grid = ET.SubElement(root, "UnstructuredGrid")
        field = ET.SubElement(grid, "FieldData")
        for name, val in (
            ("TimeValue", np.array([time], dtype=np.float64)),
            ("step", np.array([step], dtype=np.int64)),
        ):
            _data_array(field, name, val, 1)
            field[-1].set("NumberOfTuples", "1")
        piece = ET.SubElement(grid, "Piece", {"NumberOfPoints": str(n), "NumberOfCells": str(n)})
        pd_attrs = {}
        if any(name == "radius" for name, _, _ in point_data):
            pd_attrs["Scalars"] = "radius"
        if any(name == "velocity" and c == 3 for name, _, c in point_data):
            pd_attrs["Vectors"] = "velocity"
        pdata = ET.SubElement(piece, "PointData", pd_attrs)
        for name, v, ncomp in point_data:
            _data_array(pdata, name, v, ncomp)
        ET.SubElement(piece, "CellData")
        _data_array(ET.SubElement(piece, "Points"), "Points", pos, 3)
        cells = ET.SubElement(piece, "Cells")
        _data_array(cells, "connectivity", np.arange(n, dtype=np.int64), 1)
        _data_array(cells, "offsets", np.arange(1, n + 1, dtype=np.int64), 1)
        _data_array(cells, "types", np.full(n, _VTK_VERTEX, dtype=np.uint8), 1)

        fname = f"{self.prefix}_{len(self._entries):06d}.vtu"
        path = self.directory / fname
        _write_xml(root, path)
        self._entries.append((float(time), fname))
        self._last_step = int(step)
        self._write_pvd()
        return path

    def _write_pvd(self) -> None:
        root = ET.Element(
            "VTKFile", {"type": "Collection", "version": "0.1", "byte_order": "LittleEndian"}
        )
        coll = ET.SubElement(root, "Collection")
        for t, fname in self._entries:
            ET.SubElement(
                coll, "DataSet", {"timestep": repr(t), "group": "", "part": "0", "file": fname}
            )
        _write_xml(root, self.pvd_path)


def _write_xml(root: ET.Element, path: Path) -> None:
    """Write ``root`` to ``path`` through a temporary file and an atomic rename."""
    ET.indent(root, space="  ")
    tmp = path.with_name(path.name + ".tmp")
    ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True)
    os.replace(tmp, path)


def _decode(el: ET.Element, header: np.dtype) -> np.ndarray:
    dtype = _FROM_VTK.get(el.get("type", ""))
    if dtype is None:
        raise ValueError(f"unsupported VTK data type {el.get('type')!r}")
    fmt = el.get("format", "ascii")
    text = (el.text or "").strip()
    if fmt == "ascii":
        return np.array(text.split(), dtype=dtype)
    if fmt != "binary":
        raise ValueError(f"DataArray format {fmt!r} is not supported (ascii or inline binary)")
    raw = base64.b64decode("".join(text.split()))
    nbytes = int(np.frombuffer(raw[: header.itemsize], dtype=header)[0])
    if len(raw) < header.itemsize + nbytes:  # header and data encoded separately
        hlen = 4 * -(-header.itemsize // 3)
        raw = raw[: header.itemsize] + base64.b64decode(text[hlen:])
    return np.frombuffer(raw[header.itemsize : header.itemsize + nbytes], dtype=dtype).copy()


def read_vtu(path: PathLike) -> dict[str, Any]:
    """Read a single-piece ``.vtu`` written by :class:`VTKSeriesWriter` (or similar).

    Supports ascii and uncompressed inline binary data. Returns a dict with
    ``points`` (N, 3), ``point_data`` {name: (N,) or (N, k)}, ``field_data`` {name: array},
    ``connectivity``, ``offsets``, ``types`` (cells), and ``time`` / ``step`` from the
    field data (None when absent).
    """
    root = ET.parse(path).getroot()
    if root.get("type") != "UnstructuredGrid":
        raise ValueError(f"{path}: not a VTK UnstructuredGrid file")
    if root.get("compressor"):
        raise ValueError(f"{path}: compressed VTK files are not supported")
    if root.get("byte_order", "LittleEndian") != "LittleEndian":
        raise ValueError(f"{path}: big-endian VTK files are not supported")
    header = _HEADER[root.get("header_type", "UInt32")]
    grid = root.find("UnstructuredGrid")
    pieces = [] if grid is None else grid.findall("Piece")
    if len(pieces) != 1:
        raise ValueError(f"{path}: expected one Piece, found {len(pieces)}")
    piece = pieces[0]
    n = int(piece.get("NumberOfPoints", "0"))

    def arrays(parent: ET.Element | None) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for da in [] if parent is None else parent.findall("DataArray"):
            v = _decode(da, header)
            ncomp = int(da.get("NumberOfComponents", "1"))
            out[da.get("Name", f"array{len(out)}")] = v.reshape(-1, ncomp) if ncomp > 1 else v
        return out

    field = arrays(grid.find("FieldData") if grid is not None else None)
    points = next(iter(arrays(piece.find("Points")).values())).reshape(n, -1)
    cells = arrays(piece.find("Cells"))
    time = field.get("TimeValue")
    step = field.get("step")
    return {
        "points": points,
        "point_data": arrays(piece.find("PointData")),
        "field_data": field,
        "connectivity": cells.get("connectivity"),
        "offsets": cells.get("offsets"),
        "types": cells.get("types"),
        "time": None if time is None else float(time[0]),
        "step": None if step is None else int(step[0]),
    }


def read_pvd(path: PathLike) -> list[tuple[float, Path]]:
    """Return the (timestep, absolute file path) of every DataSet of a ``.pvd`` file."""
    path = Path(path)
    coll = ET.parse(path).getroot().find("Collection")
    if coll is None:
        raise ValueError(f"{path}: no Collection element")
    return [
        (float(ds.get("timestep", "0")), (path.parent / ds.get("file", "")).resolve())
        for ds in coll.findall("DataSet")
    ]
