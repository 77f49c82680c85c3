"""LAMMPS text formats: ``read_data``/``write_data`` data files and text dumps.

Only what a sphere packing needs is supported: ``atom_style sphere`` data files
(``id type diameter density x y z [ix iy iz]``, optional ``Velocities`` and ``Masses``
sections, orthogonal boxes) and the per-atom text dump format read by OVITO.
All quantities are in the file's own unit system (grainflow uses SI: m, kg/m^3, m/s,
rad/s). Files whose name ends in ``.gz`` are read and written through gzip.
"""

from __future__ import annotations

import gzip
import io
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import IO

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["DumpFrame", "LammpsData", "read_data", "read_dump", "write_data", "write_dump"]

PathLike = str | os.PathLike[str]

_AXES = ("x", "y", "z")
_SECTIONS = ("Atoms", "Velocities", "Masses")


@dataclass
class LammpsData:
    """Contents of an ``atom_style sphere`` LAMMPS data file, rows in file order.

    Attributes:
        ids: (N,) int64 atom ids.
        types: (N,) int64 atom types.
        diameter: (N,) float64 diameters [length].
        density: (N,) float64 densities [mass/length^3].
        position: (N, 3) float64 positions [length].
        image: (N, 3) int64 periodic image flags (zeros when the file has none).
        velocity: (N, 3) float64 velocities [length/time] (zeros without ``Velocities``).
        angular_velocity: (N, 3) float64 angular velocities [rad/time] (zeros likewise).
        box_lo: (3,) float64 lower box corner [length].
        box_hi: (3,) float64 upper box corner [length].
        masses: per-type masses from a ``Masses`` section, or None.
        title: the file's first line.
        has_velocities: whether the file had a ``Velocities`` section.
    """

    ids: np.ndarray
    types: np.ndarray
    diameter: np.ndarray
    density: np.ndarray
    position: np.ndarray
    image: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    masses: dict[int, float] | None = None
    title: str = ""
    has_velocities: bool = False

    @property
    def natoms(self) -> int:
        """Number of atoms N."""
        return int(self.ids.shape[0])

    @property
    def radius(self) -> np.ndarray:
        """(N,) float64 radii, diameter / 2 [length]."""
        return 0.5 * self.diameter

    @property
    def mass(self) -> np.ndarray:
        """(N,) float64 sphere masses, density * pi d^3 / 6 [mass]."""
        return self.density * (np.pi / 6.0) * self.diameter**3


def _open_text(path: PathLike, mode: str) -> IO[str]:
    """Open ``path`` as text, through gzip when its name ends in ``.gz``."""
    if str(path).endswith(".gz"):
        raw: IO[bytes] = gzip.open(path, mode.replace("t", "") + "b")  # type: ignore[assignment]
        return io.TextIOWrapper(raw, encoding="utf-8")
    return open(path, mode, encoding="utf-8")


def _numbered_lines(fh: IO[str], start: int) -> Iterator[tuple[int, str, str]]:
    """Yield (line number, content before '#' stripped, comment stripped) for each line."""
    for lineno, raw in enumerate(fh, start=start):
        text, _, comment = raw.partition("#")
        yield lineno, text.strip(), comment.strip()


def _header_line(words: list[str], lo: list[float], hi: list[float]) -> tuple[str, int]:
    """Interpret one header line; returns (keyword, count). Raises ValueError with a reason."""
    if len(words) == 4 and words[2:] in (["xlo", "xhi"], ["ylo", "yhi"], ["zlo", "zhi"]):
        k = _AXES.index(words[2][0])
        lo[k], hi[k] = float(words[0]), float(words[1])
        if not hi[k] > lo[k]:
            raise ValueError(f"empty box along {_AXES[k]}")
        return _AXES[k], 0
    if len(words) == 6 and words[3:] == ["xy", "xz", "yz"]:
        if any(float(w) != 0.0 for w in words[:3]):
            raise ValueError("triclinic boxes (nonzero xy xz yz) are not supported")
        return "tilt", 0
    count = int(words[0])
    key = " ".join(words[1:])
    if key not in ("atoms", "atom types") and count != 0:
        raise ValueError(f"unsupported header keyword {key!r}")
    return key, count


def read_data(path: PathLike) -> LammpsData:
    """Read a LAMMPS data file written for ``atom_style sphere``.

    Rows keep the file order (which need not be id order); ``Velocities`` rows are
    matched to atoms by id. Raises ValueError naming the file, the line number and the
    reason on malformed input, on a triclinic box, or on sections it does not support.
    """
    name = str(path)

    def fail(lineno: int, reason: str) -> ValueError:
        return ValueError(f"{name}:{lineno}: {reason}")

    counts: dict[str, int] = {}
    lo = [0.0, 0.0, 0.0]
    hi = [0.0, 0.0, 0.0]
    sections: dict[str, list[tuple[int, list[str]]]] = {}
    lineno = 1
    with _open_text(path, "rt") as fh:
        title = fh.readline().rstrip("\n")
        lines = _numbered_lines(fh, start=2)
        pending: tuple[int, str, str] | None = None
        for lineno, text, comment in lines:  # header: up to the first section keyword
            if not text:
                continue
            words = text.split()
            if words[0] in _SECTIONS:
                pending = (lineno, text, comment)
                break
            if words[0][0].isalpha():
                raise fail(lineno, f"unrecognized line or unsupported section {text!r}")
            try:
                key, count = _header_line(words, lo, hi)
            except (ValueError, IndexError) as exc:
                raise fail(lineno, f"bad header line {text!r}: {exc}") from None
            counts[key] = count
        if "atoms" not in counts:
            raise fail(lineno, "header has no 'atoms' line")
        missing = [ax for ax in _AXES if ax not in counts]
        if missing:
            raise fail(lineno, f"header lacks the box bounds for {', '.join(missing)}")
        while pending is not None:  # sections
            sec_line, sec_text, comment = pending
            pending = None
            section = sec_text.split()[0]
            if sec_text != section:
                raise fail(sec_line, f"unexpected text after section keyword: {sec_text!r}")
            if section in sections:
                raise fail(sec_line, f"second {section} section")
            if section == "Atoms" and comment and comment.split()[0] != "sphere":
                raise fail(
                    sec_line, f"atom style '{comment.split()[0]}' is not supported (need sphere)"
                )
            if section == "Masses" and "atom types" not in counts:
                raise fail(sec_line, "Masses section before an 'atom types' header line")
            count = counts["atom types" if section == "Masses" else "atoms"]
            rows: list[tuple[int, list[str]]] = []
            for lineno, text, comment in lines:
                if not text:
                    continue
                if len(rows) == count:
                    word = text.split()[0]
                    if word[0].isalpha() and word not in _SECTIONS:
                        raise fail(lineno, f"unsupported section {text!r}")
                    if word not in _SECTIONS:
                        raise fail(
                            lineno,
                            f"unexpected line after the {count} lines of the "
                            f"{section} section: {text!r}",
                        )
                    pending = (lineno, text, comment)
                    break
                rows.append((lineno, text.split()))
            if len(rows) < count:
                raise fail(lineno, f"{section} section ends after {len(rows)} of {count} lines")
            sections[section] = rows

    natoms = counts["atoms"]
    ntypes = counts.get("atom types")
    if natoms > 0 and "Atoms" not in sections:
        raise fail(lineno, f"header announces {natoms} atoms but there is no Atoms section")
    masses: dict[int, float] | None = None
    if "Masses" in sections:
        masses = {}
        for ln, row in sections["Masses"]:
            try:
                if len(row) != 2:
                    raise ValueError
                masses[int(row[0])] = float(row[1])
            except ValueError:
                raise fail(ln, f"Masses line must be 'type mass': {' '.join(row)!r}") from None

    ids = np.empty(natoms, dtype=np.int64)
    types = np.empty(natoms, dtype=np.int64)
    reals = np.empty((natoms, 5), dtype=np.float64)
    image = np.zeros((natoms, 3), dtype=np.int64)
    atom_lines = [ln for ln, _ in sections.get("Atoms", [])]
    for k, (ln, row) in enumerate(sections.get("Atoms", [])):
        if len(row) not in (7, 10):
            raise fail(
                ln,
                "Atoms line needs 7 or 10 columns "
                f"(id type diameter density x y z [ix iy iz]), got {len(row)}",
            )
        try:
            ids[k] = int(row[0])
            types[k] = int(row[1])
            reals[k] = [float(w) for w in row[2:7]]
            if len(row) == 10:
                image[k] = [int(w) for w in row[7:10]]
        except ValueError:
            raise fail(ln, f"bad number in Atoms line {' '.join(row)!r}") from None
        if ids[k] <= 0:
            raise fail(ln, f"atom id {ids[k]} must be positive")
        if ntypes is not None and not 1 <= types[k] <= ntypes:
            raise fail(ln, f"atom type {types[k]} outside 1..{ntypes}")
        if reals[k, 0] <= 0.0 or reals[k, 1] <= 0.0:
            raise fail(ln, "diameter and density must be positive")
    order = np.argsort(ids, kind="stable")
    sorted_ids = ids[order]
    dup = np.nonzero(sorted_ids[1:] == sorted_ids[:-1])[0]
    if dup.size:
        k = int(order[dup[0] + 1])
        raise fail(atom_lines[k], f"duplicate atom id {ids[k]}")

    velocity = np.zeros((natoms, 3), dtype=np.float64)
    omega = np.zeros((natoms, 3), dtype=np.float64)
    filled = np.zeros(natoms, dtype=bool)
    for ln, row in sections.get("Velocities", []):
        if len(row) != 7:
            raise fail(
                ln, f"Velocities line needs 7 columns (id vx vy vz wx wy wz), got {len(row)}"
            )
        try:
            aid = int(row[0])
            vals = [float(w) for w in row[1:7]]
        except ValueError:
            raise fail(ln, f"bad number in Velocities line {' '.join(row)!r}") from None
        pos = int(np.searchsorted(sorted_ids, aid))
        if pos >= natoms or sorted_ids[pos] != aid:
            raise fail(ln, f"Velocities line for unknown atom id {aid}")
        k = int(order[pos])
        if filled[k]:
            raise fail(ln, f"second Velocities line for atom id {aid}")
        filled[k] = True
        velocity[k] = vals[:3]
        omega[k] = vals[3:]

    return LammpsData(
        ids=ids,
        types=types,
        diameter=reals[:, 0].copy(),
        density=reals[:, 1].copy(),
        position=reals[:, 2:5].copy(),
        image=image,
        velocity=velocity,
        angular_velocity=omega,
        box_lo=np.array(lo),
        box_hi=np.array(hi),
        masses=masses,
        title=title,
        has_velocities="Velocities" in sections,
    )


def _write_rows(fh: IO[str], cols: Sequence[np.ndarray]) -> None:
    """Write the rows of 1-D columns (int64 or float64) to ``fh``, one line per row,
    floats in the shortest form that reads back the same number. The text is formatted
    in the compiled core (a 1e6-particle dump frame took about 5 s with ``repr`` per
    value) and written as bytes to the file under ``fh``."""
    from grainflow._core import format_rows

    arrays = [
        np.ascontiguousarray(c, dtype=np.int64 if c.dtype.kind in "biu" else np.float64)
        for c in cols
    ]
    text = format_rows(arrays)
    fh.flush()
    fh.buffer.write(text)  # type: ignore[attr-defined]


def _as(name: str, value: ArrayLike, shape: tuple[int, ...], dtype: type) -> np.ndarray:
    arr: np.ndarray = np.asarray(value, dtype=dtype)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def write_data(
    path: PathLike,
    *,
    ids: ArrayLike,
    types: ArrayLike,
    diameter: ArrayLike,
    density: ArrayLike,
    position: ArrayLike,
    box_lo: ArrayLike,
    box_hi: ArrayLike,
    image: ArrayLike | None = None,
    velocity: ArrayLike | None = None,
    angular_velocity: ArrayLike | None = None,
    title: str = "LAMMPS data file written by grainflow",
) -> None:
    """Write an ``atom_style sphere`` data file that LAMMPS ``read_data`` accepts.

    Shapes: ids, types, diameter, density (N,); position, image, velocity,
    angular_velocity (N, 3); box_lo, box_hi (3,). Floats are written in the shortest form
    that reads back the same number, so ``read_data`` returns them bit for bit. A
    ``Velocities`` section is written when velocity or angular_velocity is given (the
    other one then counts as zero).
    """
    ids_a = np.asarray(ids, dtype=np.int64)
    if ids_a.ndim != 1:
        raise ValueError(f"ids must be 1-D, got shape {ids_a.shape}")
    n = ids_a.shape[0]
    types_a = _as("types", types, (n,), np.int64)
    diam = _as("diameter", diameter, (n,), np.float64)
    dens = _as("density", density, (n,), np.float64)
    pos = _as("position", position, (n, 3), np.float64)
    lo = _as("box_lo", box_lo, (3,), np.float64)
    hi = _as("box_hi", box_hi, (3,), np.float64)
    img = None if image is None else _as("image", image, (n, 3), np.int64)
    if len(np.unique(ids_a)) != n:
        raise ValueError("ids must be unique")
    if n and (ids_a.min() <= 0 or types_a.min() <= 0):
        raise ValueError("ids and types must be positive")
    ntypes = int(types_a.max()) if n else 1
    cols = [ids_a, types_a, diam, dens] + [pos[:, k] for k in range(3)]
    if img is not None:
        cols += [img[:, k] for k in range(3)]
    title_line = " ".join(title.splitlines()) or "LAMMPS data file"
    with _open_text(path, "wt") as fh:
        fh.write(f"{title_line}\n\n{n} atoms\n{ntypes} atom types\n\n")
        for k, ax in enumerate(_AXES):
            fh.write(f"{float(lo[k])!r} {float(hi[k])!r} {ax}lo {ax}hi\n")
        fh.write("\nAtoms # sphere\n\n")
        _write_rows(fh, cols)
        if velocity is not None or angular_velocity is not None:
            zero = np.zeros((n, 3))
            vel = zero if velocity is None else _as("velocity", velocity, (n, 3), np.float64)
            om = (
                zero
                if angular_velocity is None
                else _as("angular_velocity", angular_velocity, (n, 3), np.float64)
            )
            vcols = [ids_a] + [vel[:, k] for k in range(3)] + [om[:, k] for k in range(3)]
            fh.write("\nVelocities\n\n")
            _write_rows(fh, vcols)


@dataclass
class DumpFrame:
    """One snapshot of a LAMMPS text dump.

    Attributes:
        step: the timestep number.
        box_lo, box_hi: (3,) float64 box bounds [length].
        boundary: the three boundary flags of the BOX BOUNDS line, e.g. ("pp", "pp", "ff").
        columns: every per-atom column by its header name, (N,) each; ``id`` and ``type``
            are int64, the others float64.
    """

    step: int
    box_lo: np.ndarray
    box_hi: np.ndarray
    boundary: tuple[str, ...]
    columns: dict[str, np.ndarray] = field(default_factory=dict)

    def _stack(self, names: Sequence[str]) -> np.ndarray | None:
        if not all(c in self.columns for c in names):
            return None
        return np.stack([self.columns[c] for c in names], axis=1)

    @property
    def ids(self) -> np.ndarray:
        """(N,) int64 atom ids."""
        return self.columns["id"]

    @property
    def types(self) -> np.ndarray | None:
        """(N,) int64 atom types, or None without a ``type`` column."""
        return self.columns.get("type")

    @property
    def position(self) -> np.ndarray | None:
        """(N, 3) positions from columns x y z, or None."""
        return self._stack(("x", "y", "z"))

    @property
    def velocity(self) -> np.ndarray | None:
        """(N, 3) velocities from columns vx vy vz, or None."""
        return self._stack(("vx", "vy", "vz"))

    @property
    def radius(self) -> np.ndarray | None:
        """(N,) radii, or None without a ``radius`` column."""
        return self.columns.get("radius")


def write_dump(
    path: PathLike,
    step: int,
    ids: ArrayLike,
    types: ArrayLike,
    position: ArrayLike,
    velocity: ArrayLike,
    radius: ArrayLike,
    box_lo: ArrayLike,
    box_hi: ArrayLike,
    append: bool = True,
    *,
    periodic: Sequence[bool] | bool = (True, True, True),
) -> None:
    """Write one snapshot in LAMMPS text dump format (``id type x y z vx vy vz radius``).

    Shapes: ids, types, radius (N,); position, velocity (N, 3); box_lo, box_hi (3,).
    With ``append`` the snapshot is added at the end of an existing file (as LAMMPS
    does for a series); otherwise the file is replaced. ``periodic`` sets the BOX BOUNDS
    flags ("pp" periodic, "ff" fixed) that OVITO uses for periodic images.
    """
    ids_a = np.asarray(ids, dtype=np.int64)
    if ids_a.ndim != 1:
        raise ValueError(f"ids must be 1-D, got shape {ids_a.shape}")
    n = ids_a.shape[0]
    types_a = _as("types", types, (n,), np.int64)
    pos = _as("position", position, (n, 3), np.float64)
    vel = _as("velocity", velocity, (n, 3), np.float64)
    rad = _as("radius", radius, (n,), np.float64)
    lo = _as("box_lo", box_lo, (3,), np.float64)
    hi = _as("box_hi", box_hi, (3,), np.float64)
    per = [bool(periodic)] * 3 if isinstance(periodic, bool) else [bool(p) for p in periodic]
    if len(per) != 3:
        raise ValueError("periodic needs three flags")
    flags = " ".join("pp" if p else "ff" for p in per)
    cols = [ids_a, types_a] + [pos[:, k] for k in range(3)]
    cols += [vel[:, k] for k in range(3)] + [rad]
    with _open_text(path, "at" if append else "wt") as fh:
        fh.write(f"ITEM: TIMESTEP\n{int(step)}\nITEM: NUMBER OF ATOMS\n{n}\n")
        fh.write(f"ITEM: BOX BOUNDS {flags}\n")
        fh.writelines(f"{float(lo[k])!r} {float(hi[k])!r}\n" for k in range(3))
        fh.write("ITEM: ATOMS id type x y z vx vy vz radius\n")
        _write_rows(fh, cols)


def read_dump(path: PathLike) -> list[DumpFrame]:
    """Read every snapshot of a LAMMPS text dump (orthogonal box, any ATOMS columns).

    Returns the frames in file order. Raises ValueError naming the file and the line
    number on malformed input.
    """
    name = str(path)
    frames: list[DumpFrame] = []
    with _open_text(path, "rt") as fh:
        lines = [ln.rstrip("\n") for ln in fh]
    k = 0

    def fail(idx: int, reason: str) -> ValueError:
        return ValueError(f"{name}:{idx + 1}: {reason}")

    def expect(idx: int, prefix: str) -> str:
        if idx >= len(lines) or not lines[idx].startswith(prefix):
            got = lines[idx] if idx < len(lines) else "end of file"
            raise fail(idx, f"expected '{prefix}', got {got!r}")
        return lines[idx][len(prefix) :].strip()

    while k < len(lines):
        if not lines[k].strip():
            k += 1
            continue
        expect(k, "ITEM: TIMESTEP")
        try:
            step = int(lines[k + 1].split()[0])
            expect(k + 2, "ITEM: NUMBER OF ATOMS")
            n = int(lines[k + 3].split()[0])
        except (IndexError, ValueError):
            raise fail(k + 1, "bad TIMESTEP / NUMBER OF ATOMS block") from None
        flags = tuple(expect(k + 4, "ITEM: BOX BOUNDS").split())
        if len(flags) != 3:
            raise fail(k + 4, "only orthogonal boxes (three boundary flags) are supported")
        bounds = np.empty((3, 2))
        for a in range(3):
            try:
                vals = lines[k + 5 + a].split()
                if len(vals) != 2:
                    raise ValueError
                bounds[a] = [float(v) for v in vals]
            except (IndexError, ValueError):
                raise fail(k + 5 + a, "box bounds line must be 'lo hi'") from None
        names = expect(k + 8, "ITEM: ATOMS").split()
        if "id" not in names:
            raise fail(k + 8, "ATOMS columns lack 'id'")
        start = k + 9
        if start + n > len(lines):
            raise fail(len(lines) - 1, f"snapshot at step {step} ends before its {n} atoms")
        table = np.empty((n, len(names)), dtype=np.float64)
        ints = {c for c in ("id", "type") if c in names}
        int_table: dict[str, np.ndarray] = {c: np.empty(n, dtype=np.int64) for c in ints}
        for r in range(n):
            row = lines[start + r].split()
            if len(row) != len(names):
                raise fail(start + r, f"atom line has {len(row)} columns, expected {len(names)}")
            try:
                for c in ints:
                    int_table[c][r] = int(row[names.index(c)])
                table[r] = [float(v) for v in row]
            except ValueError:
                raise fail(start + r, f"bad number in atom line {lines[start + r]!r}") from None
        columns = {
            c: (int_table[c] if c in ints else table[:, j].copy()) for j, c in enumerate(names)
        }
        frames.append(DumpFrame(step, bounds[:, 0].copy(), bounds[:, 1].copy(), flags, columns))
        k = start + n
    return frames
