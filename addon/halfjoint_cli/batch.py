"""``halfjoint batch INPUTS... --out DIR``: many shots, locally or on a Dask cluster.

INPUTS are ``.blend`` scenes (baked), motion clips (analysed) and manifests (CSV/JSON, one
shot per row: batch_plan.py). Every row is checked before anything runs. Each shot is one
``halfjoint batch-shot`` command (batch_shot.py), the same wherever it runs: ``--jobs N``
local processes (default), or ``--engine dask --scheduler tcp://HOST:8786`` (batch_engines).
Shots already done with the same inputs, settings and module version are skipped
(``--force`` redoes them); a failing shot is reported and the others go on; the exit code is
1 when any shot failed. The report, DIR/batch.csv and DIR/index.html, is written at the end
(batch_report.py).

    DIR/shots/NAME/      the shot's reports + shot.json (complete or absent)
    DIR/logs/NAME.log    the shot command's output; NAME.run.json its last attempt
"""

import json
import os
import sys
import time

from . import batch_engines, batch_key, batch_plan, batch_report, batch_shot, checks
from .main import UsageError


def add_parser(sub):
    p = sub.add_parser(
        "batch", help="many shots (scenes, clips, manifests) locally or on a Dask cluster"
    )
    p.add_argument("inputs", nargs="*", metavar="INPUT",
                   help=".blend (bake), .bvh/.fbx (analyze), or a .csv/.json manifest "
                        "(none with --report-only: every shot found in DIR)")  # fmt: skip
    p.add_argument("--out", required=True, metavar="DIR", help="the batch's folder")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="local shot processes at a time (default 1)")  # fmt: skip
    p.add_argument("--engine", choices=("local", "dask"), default="local")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786", help="the Dask scheduler")
    p.add_argument("--force", action="store_true", help="redo shots that are done")
    p.add_argument("--report-only", action="store_true",
                   help="run nothing: report the shots done (e.g. by a farm), the rest 'not run'")  # fmt: skip
    return p


def _fmt_s(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}h{s // 60 % 60:02d}m{s % 60:02d}s" if s >= 3600 else (
        f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s")  # fmt: skip


class Progress:
    """One line per finished shot, with the overall bar and an ETA from the shots run so
    far (skipped ones cost nothing and do not count in the rate)."""

    WIDTH = 20

    def __init__(self, total: int, workers: int):
        self.total, self.done, self.ran, self.workers = total, 0, 0, max(1, workers)
        self.t0 = time.time()

    def line(self, name: str, result: dict) -> str:
        self.done += 1
        if result["status"] not in ("skipped", "done"):
            self.ran += 1
        elapsed = time.time() - self.t0
        left = self.total - self.done
        if left == 0:
            eta = "done"
        elif self.ran:
            per_wave = elapsed / self.ran * min(self.workers, max(self.ran, 1))
            eta = "ETA " + _fmt_s(per_wave * -(-left // self.workers))
        else:
            eta = "ETA ?"
        fill = self.WIDTH * self.done // self.total
        what = result["status"]
        if what == "failed":
            what += f" (exit {result.get('exit_code')}): {result.get('error', '')}"
        elif what == "ok":
            what += f" in {result.get('wall_s', 0.0):.1f} s on {result.get('host', '?')}"
        return (
            f"[{self.done}/{self.total}] {name}: {what}  |{'#' * fill}{'.' * (self.WIDTH - fill)}| "
            f"{100 * self.done // self.total}% elapsed {_fmt_s(elapsed)} {eta}"
        )


# The closing line's counts: status names of the report's rows (batch_report.shot_row).
COUNTED = {"done": ("ok",), "skipped": ("skipped", "done"), "not run": ("not run",),
           "failed": ("failed",)}  # fmt: skip


def shot_command(out: str, shot, force: bool, python: str | None = sys.executable) -> list:
    """The shot's ``batch-shot`` command. Locally under this interpreter; elsewhere (Dask)
    ``python=None``: scripts/halfjoint's own ``#!/usr/bin/env python3`` on that machine, as
    a farm runs it (the launcher needs only the standard library)."""
    argv = [batch_shot.HALFJOINT, "batch-shot", "--out", out, "--name", shot.name]
    argv = ([python] if python else []) + argv + (["--force"] if force else [])
    return argv + ["--", *shot.command_args()]


def _result_of(name: str, rc: int, stdout: str, stderr: str) -> dict:
    """The shot command's JSON line; a command that died before printing it is a failure."""
    for line in reversed((stdout or "").strip().splitlines()):
        try:
            doc = json.loads(line)
        except ValueError:
            continue
        if isinstance(doc, dict) and "status" in doc:
            return doc
    err = (stderr or "").strip().splitlines()
    return {"shot": name, "status": "failed", "exit_code": rc,
            "error": err[-1] if err else f"the shot command ended with exit code {rc}"}  # fmt: skip


def run(args) -> int:
    checks.integer("--jobs", args.jobs, 1, 256)
    if args.engine == "dask" and not args.scheduler:
        raise UsageError("--engine dask needs --scheduler tcp://HOST:8786")
    if args.engine == "local" and args.scheduler:
        raise UsageError("--scheduler is for --engine dask")
    if args.report_only and (args.force or args.engine != "local"):
        raise UsageError("--report-only runs nothing: no --force, no --engine")
    out = checks.out_dir(args.out, names=(), force=True)
    if not args.inputs and not args.report_only:
        raise UsageError("no INPUT: give scenes, clips or manifests (or --report-only)")
    try:
        shots = batch_plan.plan(args.inputs) if args.inputs else batch_plan.from_folder(out)
    except batch_plan.PlanError as exc:
        raise UsageError(
            f"{len(exc.problems)} problem(s) in the batch, nothing was run:\n  "
            + "\n  ".join(exc.problems)
        ) from None
    client = batch_engines.connect_dask(args.scheduler) if args.engine == "dask" else None
    os.makedirs(os.path.join(out, "shots"), exist_ok=True)
    os.makedirs(os.path.join(out, "logs"), exist_ok=True)

    results, commands = {}, {}
    workers = args.jobs if client is None else len(client.scheduler_info()["workers"])
    progress = Progress(len(shots), workers)
    where = f"{args.jobs} local process(es)" if client is None else (
        f"Dask at {args.scheduler} ({workers} worker(s))")  # fmt: skip
    print(f"halfjoint batch: {len(shots)} shot(s) into {out}, {where}", flush=True)
    if client is not None and workers == 0:
        print("halfjoint batch: warning: the scheduler has no workers yet; the shots wait for "
              "one (start `dask worker ADDRESS` on a machine)", file=sys.stderr, flush=True)  # fmt: skip

    def finished(name, result):
        results[name] = result
        print(progress.line(name, result), flush=True)

    for s in shots:  # done shots are skipped here, without starting anything
        folder = os.path.join(out, "shots", s.name)
        if not args.inputs:  # the folder's own shots: the report reads their state
            continue
        if not args.force:
            ns = batch_key.parse_command(s.command_args())
            key = batch_key.shot_key(ns, batch_key.file_sha256(s.input))
            if batch_shot.is_done(folder, key):
                status = "done" if args.report_only else "skipped"
                finished(s.name, {"shot": s.name, "status": status, "exit_code": 0})
                continue
        if args.report_only:  # not done with these inputs and settings
            finished(s.name, {"shot": s.name, "status": "not run"})
        else:
            commands[s.name] = shot_command(out, s, args.force, None if client else sys.executable)

    def done(name, rc, stdout, stderr):
        finished(name, _result_of(name, rc, stdout, stderr))

    try:
        if client is None:
            batch_engines.run_local(commands, args.jobs, done)
        elif commands:
            batch_engines.run_dask(commands, client, done)
    except KeyboardInterrupt:
        print("halfjoint batch: interrupted; finished shots are kept, run again to resume",
              file=sys.stderr)  # fmt: skip
        return 130
    finally:
        if client is not None:
            client.close()
    paths, rows = batch_report.write(out, shots, results)
    failed = [r["shot"] for r in rows if r["status"] == "failed"]
    for p in paths:
        print(f"halfjoint batch: wrote {p}")
    count = {k: sum(r["status"] in v for r in rows) for k, v in COUNTED.items()}
    print(f"halfjoint batch: {', '.join(f'{n} {k}' for k, n in count.items() if n or k != 'not run')}"
          f"{': ' + ', '.join(failed) if failed else ''}", flush=True)  # fmt: skip
    return 1 if count["failed"] or count["not run"] else 0
