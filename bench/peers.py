"""Peer-code side of the settled-bed benchmark (LAMMPS and LIGGGHTS).

The peers are for comparison only; grainflow never depends on them. On Debian:
``apt-get install -y lammps liggghts`` gives ``lmp``, ``liggghts`` and ``mpirun``.

Typical use::

    from peers import prepare_workdir, run_peer
    work = prepare_workdir()                 # bench/_work/ with the data and the .in files
    r = run_peer("lammps", ranks=2, work_dir=work)
    print(r["particle_steps_per_s"], r["kinetic_energy"])

``run_peer`` returns ``None`` (after printing why) when the executable (or
``mpirun`` for more than one rank) is missing, so that a harness can carry on
with whatever is installed. It raises ``PeerError`` when the code ran but failed
(non-zero exit, timeout, no ``Loop time`` line).

Notes on the kinetic energy: the LAMMPS/LIGGGHTS thermo keyword ``ke`` is the
total *translational* kinetic energy, sum(m v^2)/2 (no rotational part; the
centre-of-mass degrees of freedom only change the temperature, not ``ke``).
``rotational_ke=True`` adds ``compute erotate/sphere`` to the thermo output so
that the rotational part is reported too.
"""

from __future__ import annotations

import gzip
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent
REPO_ROOT = BENCH_DIR.parent
#: The read-only shared folder sits next to the repository root.
DEFAULT_SHARED_BENCH = REPO_ROOT.parent / "shared" / "bench"
DEFAULT_WORK_DIR = BENCH_DIR / "_work"
DATA_NAME = "settled80k.data"
#: Number of steps in the shipped input files (``run 3000``).
DEFAULT_STEPS = 3000
#: Seconds a single peer run may take before it is killed.
DEFAULT_TIMEOUT_S = 1800.0


class PeerError(RuntimeError):
    """A peer code was found and started but did not produce a usable result."""


@dataclass(frozen=True)
class Peer:
    key: str  # name used on the command line of run_bench.py
    code: str  # "LAMMPS" or "LIGGGHTS"
    style: str  # contact model, human-readable
    executable: str  # program name looked up on PATH
    input_file: str  # file name in the shared bench folder
    same_law: bool = False  # same contact law as bench/settled80k.toml (KE cross-check)


PEERS: dict[str, Peer] = {
    "lammps": Peer(
        "lammps",
        "LAMMPS",
        "gran/hertz/history",
        "lmp",
        "lammps_hertz_history.in",
        same_law=True,
    ),
    "lammps_granular": Peer(
        "lammps_granular",
        "LAMMPS",
        "granular hertz/material + mindlin",
        "lmp",
        "lammps_granular_mindlin.in",
    ),
    "liggghts": Peer(
        "liggghts",
        "LIGGGHTS",
        "hertz + tangential history",
        "liggghts",
        "liggghts_hertz_history.in",
    ),
}

_LOOP_RE = re.compile(
    r"Loop time of\s+(?P<t>\S+)\s+on\s+(?P<p>\d+)\s+procs?\s+for\s+(?P<s>\d+)\s+steps?"
    r"\s+with\s+(?P<a>\d+)\s+atoms"
)
_NUMBER_RE = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
# thermo column names as printed by LAMMPS / LIGGGHTS -> names used here
_THERMO_NAMES = {
    "step": "step",
    "atoms": "atoms",
    "kineng": "ke",
    "ke": "ke",
    "cpu": "cpu",
    "c_erot": "erot",
}


# --------------------------------------------------------------------------- set-up


def find_executable(name: str) -> str | None:
    """Full path of ``name`` on PATH, or None."""
    return shutil.which(name)


def executables() -> dict[str, str | None]:
    """Paths of ``lmp``, ``liggghts`` and ``mpirun`` (None where missing)."""
    return {name: find_executable(name) for name in ("lmp", "liggghts", "mpirun")}


def prepare_workdir(
    work_dir: str | os.PathLike | None = None,
    shared_dir: str | os.PathLike | None = None,
) -> Path:
    """Create the scratch folder and fill it with the workload.

    Decompresses ``settled80k.data.gz`` from the shared bench folder (default
    ``../shared/bench`` from the repository root, or ``$GRAINFLOW_SHARED_BENCH``)
    into ``work_dir`` (default ``bench/_work/``) unless an up-to-date copy is
    already there, and copies the peer ``.in`` files. Returns the work folder.
    """
    work = Path(work_dir) if work_dir is not None else DEFAULT_WORK_DIR
    shared = Path(
        shared_dir
        if shared_dir is not None
        else os.environ.get("GRAINFLOW_SHARED_BENCH", DEFAULT_SHARED_BENCH)
    )
    if not shared.is_dir():
        raise FileNotFoundError(f"shared bench folder not found: {shared}")
    work.mkdir(parents=True, exist_ok=True)

    src = shared / (DATA_NAME + ".gz")
    dst = work / DATA_NAME
    if not dst.exists() or dst.stat().st_mtime < src.stat().st_mtime:
        tmp = dst.with_suffix(".data.part")
        with gzip.open(src, "rb") as fin, open(tmp, "wb") as fout:
            shutil.copyfileobj(fin, fout, 1 << 20)
        os.replace(tmp, dst)
        # stamp with the archive's time so the freshness check above is stable
        st = src.stat()
        os.utime(dst, (st.st_atime, st.st_mtime))

    for peer in PEERS.values():
        shutil.copyfile(shared / peer.input_file, work / peer.input_file)
    return work


def read_data_box(path: str | os.PathLike) -> dict:
    """Atom count and box bounds from the header of a LAMMPS data file."""
    out: dict = {}
    with open(path) as fh:
        for line in fh:
            toks = line.split()
            if len(toks) >= 2 and toks[1] == "atoms":
                out["atoms"] = int(toks[0])
            elif len(toks) == 4 and toks[2].endswith("lo") and toks[3].endswith("hi"):
                out[toks[2][:-2]] = (float(toks[0]), float(toks[1]))
            elif toks and toks[0] == "Atoms":
                break
    return out


def write_input(
    peer: Peer | str,
    work_dir: str | os.PathLike,
    steps: int = DEFAULT_STEPS,
    thermo_every: int | None = None,
    rotational_ke: bool = False,
    data_file: str | None = None,
) -> Path:
    """Input file for ``peer`` in ``work_dir``, adapted to ``steps``.

    With the defaults (3000 steps, shipped thermo interval, no rotational KE, the
    shipped data file) this is the shipped file itself. Otherwise a derived copy is
    written with the ``run`` line (and ``thermo`` interval, default ``steps // 3``)
    replaced, ``read_data`` pointed at ``data_file`` (a name in ``work_dir``) if given
    and, if asked, ``compute erotate/sphere`` added to the thermo output.
    """
    peer = PEERS[peer] if isinstance(peer, str) else peer
    work = Path(work_dir)
    base = work / peer.input_file
    if steps == DEFAULT_STEPS and thermo_every is None and not rotational_ke and data_file is None:
        return base
    if thermo_every is None:
        thermo_every = 1000 if steps == DEFAULT_STEPS else max(1, steps // 3)
    out_lines = []
    for line in base.read_text().splitlines():
        word = line.split()[0] if line.split() else ""
        if word == "run":
            line = f"run             {steps}"
        elif word == "read_data" and data_file is not None:
            line = f"read_data       {data_file}"
        elif word == "thermo":
            line = f"thermo          {thermo_every}"
        elif word == "thermo_style" and rotational_ke:
            out_lines.append("compute         erot all erotate/sphere")
            line = "thermo_style    custom step atoms ke c_erot cpu"
        out_lines.append(line)
    suffix = f".s{steps}.t{thermo_every}" + (".erot" if rotational_ke else "")
    if data_file is not None:
        suffix += "." + Path(data_file).stem
    path = work / (Path(peer.input_file).stem + suffix + ".in")
    path.write_text("\n".join(out_lines) + "\n")
    return path


# --------------------------------------------------------------------------- parsing


def parse_loop_time(text: str) -> dict | None:
    """The last ``Loop time of T on P procs for S steps with A atoms`` line."""
    matches = list(_LOOP_RE.finditer(text))
    if not matches:
        return None
    m = matches[-1]
    return {
        "loop_time_s": float(m["t"]),
        "procs": int(m["p"]),
        "steps": int(m["s"]),
        "atoms": int(m["a"]),
    }


def parse_thermo(text: str) -> list[dict]:
    """Thermo rows of the last run block (``thermo_style custom step atoms ke cpu``).

    Each row is a dict keyed ``step``, ``atoms``, ``ke``, ``cpu`` (and ``erot``
    when the rotational energy was asked for); unknown columns keep their
    printed name in lower case.
    """
    blocks: list[list[dict]] = []
    header: list[str] | None = None
    for line in text.splitlines():
        toks = line.split()
        if toks and toks[0] == "Step":
            header = [_THERMO_NAMES.get(t.lower(), t.lower()) for t in toks]
            blocks.append([])
            continue
        if header is None:
            continue
        if len(toks) == len(header) and all(_NUMBER_RE.match(t) for t in toks):
            row = {}
            for name, tok in zip(header, toks, strict=True):
                row[name] = int(tok) if name in ("step", "atoms") else float(tok)
            blocks[-1].append(row)
        elif toks and toks[0] in ("Loop", "ERROR", "ERROR:"):
            header = None
    return blocks[-1] if blocks else []


def parse_version(text: str) -> str | None:
    """``LAMMPS (29 Sep 2021 - Update 2)`` / ``LIGGGHTS (Version ... 3.8.0, ...)``."""
    for line in text.splitlines()[:20]:
        m = re.match(r"^(LAMMPS|LIGGGHTS)\s*\((.*?)\)\s*$", line.strip())
        if m:
            ver = m[2]
            if m[1] == "LIGGGHTS":
                v = re.search(r"LIGGGHTS-\w+\s+([\d.]+)", ver)
                ver = v[1] if v else ver.split(",")[0]
            return f"{m[1]} {ver}"
    return None


# --------------------------------------------------------------------------- running


def peer_command(
    peer: Peer | str,
    ranks: int,
    input_path: str | os.PathLike,
    log_path: str | os.PathLike | None = None,
) -> list[str] | None:
    """argv for running ``peer`` on ``ranks`` MPI ranks; None (printed) if not installed."""
    peer = PEERS[peer] if isinstance(peer, str) else peer
    exe = find_executable(peer.executable)
    if exe is None:
        print(
            f"[peers] {peer.code} skipped: executable '{peer.executable}' not on PATH "
            f"(apt-get install -y {peer.code.lower()})"
        )
        return None
    argv = [exe, "-in", str(input_path)]
    if log_path is not None:
        argv += ["-log", str(log_path)]
    if ranks > 1:
        mpirun = find_executable("mpirun")
        if mpirun is None:
            print(f"[peers] {peer.code} on {ranks} ranks skipped: 'mpirun' not on PATH")
            return None
        argv = [mpirun, "--allow-run-as-root", "-np", str(ranks)] + argv
    return argv


# Starts the command and writes its peak resident memory (wait4) to the file named by
# the first argument. Linux counts, in a child's peak, the memory of the process it was
# forked from at the time of the fork (the old image's peak is kept across exec): a
# command started straight from a driver that has held a large bed reports at least the
# driver's peak (`true` reported 496 MB after the driver had held 480). Started from
# this small launcher, the command's figure is its own (plus the launcher's 8 MB).
_RSS_LAUNCHER = """
import json, os, sys
pid = os.fork()
if pid == 0:
    try:
        os.execvp(sys.argv[2], sys.argv[2:])
    finally:
        os._exit(127)
_, status, ru = os.wait4(pid, 0)
with open(sys.argv[1], "w") as f:
    json.dump({"maxrss_kb": ru.ru_maxrss}, f)
code = os.waitstatus_to_exitcode(status)
sys.exit(code if code >= 0 else 128 - code)
"""


def run_command(
    argv: list[str],
    cwd: str | os.PathLike,
    stdout_path: str | os.PathLike,
    timeout_s: float | None = None,
    env: dict | None = None,
) -> dict:
    """Run ``argv`` in its own session with stdout+stderr to a file.

    Returns ``{returncode, wall_s, peak_rss_kb, timed_out}``; ``peak_rss_kb`` is
    the largest resident set of the process or any of its descendants (wait4, from a
    small launcher process so that the driver's own memory is not counted; None if the
    run was killed). On timeout the whole process group is killed.
    """
    t0 = time.perf_counter()
    rss_file = Path(stdout_path).with_name(Path(stdout_path).name + ".rss.json")
    rss_file.unlink(missing_ok=True)
    argv = [sys.executable, "-c", _RSS_LAUNCHER, str(rss_file.resolve())] + list(argv)
    with open(stdout_path, "wb") as out:
        proc = subprocess.Popen(
            argv,
            cwd=cwd,
            stdout=out,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
    timed_out = False
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid == proc.pid:
            break
        if timeout_s is not None and time.perf_counter() - t0 > timeout_s:
            timed_out = True
            try:
                os.killpg(proc.pid, signal.SIGTERM)
                time.sleep(2.0)
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            pid, status, usage = os.wait4(proc.pid, 0)
            break
        time.sleep(0.05)
    proc.returncode = os.waitstatus_to_exitcode(status)  # tell Popen it is reaped
    peak = None
    if rss_file.exists():
        try:
            peak = json.loads(rss_file.read_text())["maxrss_kb"]
        except (ValueError, KeyError):
            peak = None
        rss_file.unlink(missing_ok=True)
    return {
        "returncode": proc.returncode,
        "wall_s": time.perf_counter() - t0,
        "peak_rss_kb": peak,
        "timed_out": timed_out,
    }


def run_peer(
    peer: Peer | str,
    ranks: int = 1,
    steps: int = DEFAULT_STEPS,
    work_dir: str | os.PathLike | None = None,
    timeout_s: float | None = DEFAULT_TIMEOUT_S,
    rotational_ke: bool = False,
    prepare: bool = True,
    data_file: str | None = None,
) -> dict | None:
    """Run one peer input on ``ranks`` MPI ranks and return its figures.

    Returns a dict with ``code``, ``style``, ``ranks``, ``steps``, ``atoms``,
    ``loop_time_s``, ``particle_steps_per_s`` (= atoms*steps/loop time),
    ``kinetic_energy`` (translational KE at the last step, J), ``thermo``
    (all thermo rows), ``version``, ``wall_s``, ``peak_rss_kb`` (largest rank),
    ``command``, ``log``. Returns None, printing why, when the executable or
    ``mpirun`` is missing; raises PeerError when the run fails. ``data_file``: run the
    input on this data file (a name in the work folder) instead of the workload's.
    """
    peer = PEERS[peer] if isinstance(peer, str) else peer
    if ranks < 1:
        raise ValueError("ranks must be >= 1")
    work = Path(work_dir) if work_dir is not None else DEFAULT_WORK_DIR
    if prepare:
        work = prepare_workdir(work)
    input_path = write_input(
        peer, work, steps=steps, rotational_ke=rotational_ke, data_file=data_file
    )
    tag = f"{peer.key}.np{ranks}.s{steps}"
    log_path = work / f"{tag}.log"
    out_path = work / f"{tag}.out"
    argv = peer_command(peer, ranks, input_path.name, log_path.name)
    if argv is None:
        return None

    env = dict(os.environ)
    env["OMP_NUM_THREADS"] = "1"  # pure MPI, one thread per rank
    res = run_command(argv, cwd=work, stdout_path=out_path, timeout_s=timeout_s, env=env)
    text = out_path.read_text(errors="replace")
    if res["timed_out"]:
        raise PeerError(
            f"{peer.code} {peer.style} np={ranks} timed out after {timeout_s} s; see {out_path}"
        )
    loop = parse_loop_time(text)
    if res["returncode"] != 0 or loop is None:
        tail = "\n".join(text.splitlines()[-15:])
        raise PeerError(
            f"{peer.code} {peer.style} np={ranks} failed "
            f"(exit {res['returncode']}); see {out_path}\n{tail}"
        )
    if loop["procs"] != ranks:
        raise PeerError(f"{peer.code} ran on {loop['procs']} procs, asked for {ranks}")
    thermo = parse_thermo(text)
    ke = thermo[-1]["ke"] if thermo and "ke" in thermo[-1] else None
    result = {
        "code": peer.code,
        "style": peer.style,
        "key": peer.key,
        "ranks": ranks,
        "steps": loop["steps"],
        "atoms": loop["atoms"],
        "loop_time_s": loop["loop_time_s"],
        "particle_steps_per_s": loop["atoms"] * loop["steps"] / loop["loop_time_s"],
        "same_law": peer.same_law,
        "kinetic_energy": ke,
        "thermo": thermo,
        "version": parse_version(text),
        "wall_s": res["wall_s"],
        "peak_rss_kb": res["peak_rss_kb"],
        "command": " ".join([Path(argv[0]).name] + argv[1:]),
        "log": str(out_path),
    }
    if rotational_ke and thermo and "erot" in thermo[-1]:
        result["rotational_kinetic_energy"] = thermo[-1]["erot"]
    return result


def main(argv: list[str] | None = None) -> int:
    """``python bench/peers.py [peer ...] [--ranks N] [--steps S]``: run peers, print figures."""
    import argparse

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("peers", nargs="*", help=f"any of {', '.join(PEERS)} (default: all)")
    ap.add_argument("--ranks", type=int, default=1)
    ap.add_argument("--steps", type=int, default=DEFAULT_STEPS)
    ap.add_argument("--erot", action="store_true", help="also print the rotational KE")
    args = ap.parse_args(argv)
    unknown = [k for k in args.peers if k not in PEERS]
    if unknown:
        ap.error(f"unknown peer(s) {unknown}; choose from {list(PEERS)}")
    print("executables:", executables())
    for key in args.peers or list(PEERS):
        r = run_peer(key, ranks=args.ranks, steps=args.steps, rotational_ke=args.erot)
        if r is None:
            continue
        rows = ", ".join(f"{t['step']}: {t['ke']:.6e}" for t in r["thermo"])
        print(
            f"{r['code']} {r['style']} np={r['ranks']}: {r['particle_steps_per_s']:.3e} "
            f"particle-steps/s (loop {r['loop_time_s']:.2f} s); ke {rows}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
