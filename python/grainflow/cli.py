"""The ``grainflow`` command line: run, resume, info, verify, models.

Bad input exits with code 2 and a one-line error naming the key, the value and why.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from grainflow.errors import ScenarioError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="grainflow", description="Discrete element simulations of granular matter."
    )
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a TOML scenario")
    r.add_argument("scenario", type=Path)
    r.add_argument("--out", type=Path, required=True, help="output folder")
    r.add_argument("--threads", type=int, default=None, help="worker threads (default all cores)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    s = sub.add_parser("resume", help="continue a run from its checkpoint")
    s.add_argument("checkpoint", type=Path)
    s.add_argument("--threads", type=int, default=None)
    s.add_argument("--no-progress", action="store_true")
    i = sub.add_parser("info", help="summarise a run file (run.h5)")
    i.add_argument("run", type=Path)
    v = sub.add_parser("verify", help="run the contact-law verification suite (docs/verify.md)")
    v.add_argument("--quick", action="store_true", help="fewer cases, coarser steps (< 1 min)")
    v.add_argument("--json", type=Path, default=None, help="write the rows as JSON to FILE")
    v.add_argument("--plots", type=Path, default=None, help="one PNG per test into DIR")
    sub.add_parser("models", help="list the contact laws and their parameters")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            from grainflow.runner import run_scenario
            from grainflow.scenario import load

            sc = load(args.scenario)
            summary = run_scenario(
                sc, args.out, threads=args.threads, progress=not args.no_progress
            )
            print(summary.text())
        elif args.command == "resume":
            from grainflow.runner import resume

            if not args.checkpoint.exists():
                raise ScenarioError("checkpoint", str(args.checkpoint), "file not found")
            print(
                resume(args.checkpoint, threads=args.threads, progress=not args.no_progress).text()
            )
        elif args.command == "verify":
            import time

            from grainflow.verify import format_table, run_suite, write_json

            t0 = time.perf_counter()
            rows = run_suite(
                quick=args.quick,
                plots=args.plots,
                progress=lambda name, sec: print(f"{name}: {sec:.1f} s", file=sys.stderr),
            )
            print(format_table(rows))
            print(f"wall-clock time: {time.perf_counter() - t0:.1f} s")
            if args.json is not None:
                write_json(rows, args.json)
            if not all(r.passed for r in rows):
                return 1
        elif args.command == "models":
            from grainflow.models import format_models

            print(format_models())
        else:
            from grainflow.io.h5md import summarize

            if not args.run.exists():
                raise ScenarioError("run", str(args.run), "file not found")
            print(summarize(args.run))
    except ScenarioError as e:
        print(f"grainflow: error: {e}", file=sys.stderr)
        return 2
    except FloatingPointError as e:
        print(f"grainflow: error: the run blew up: {e}; see failed_checkpoint.h5", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
