"""``halfjoint batch-shot --out DIR -- bake SCENE [options]``: one shot of a batch.

The per-shot command every engine runs (the local pool, a Dask worker, a farm's task):
it runs ``halfjoint bake`` or ``halfjoint analyze`` with the given options into a temporary
folder inside ``DIR/shots``, adds ``shot.json`` (the resume key and each file's SHA-256) and
moves the folder into place as ``DIR/shots/NAME`` in one rename: a shot folder is complete
or absent. A folder whose key matches is left alone (skipped) unless ``--force``.

The command's own output goes to ``DIR/logs/NAME.log`` (appended, one header per attempt);
``DIR/logs/NAME.run.json`` records the last attempt (status, exit code, host, wall time);
stdout gets one JSON line, the result the batch reads. Exit code: 0 done or skipped, else
the shot command's (2 bad input, 1 failure, 130 interrupted).

When the process that started it dies (a killed Dask worker, a killed batch), the shot
command is killed too (it runs in its own process group, watched), so no orphan Blender
finishes a shot that is being re-run elsewhere.
"""

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

from . import batch_key, batch_plan
from .launch import ROOT
from .main import UsageError

SHOT_FILE = "shot.json"
TMP_MARK = ".tmp-"  # DIR/shots/.NAME.tmp-HOST-PID-xxxx: an unfinished attempt
HALFJOINT = os.path.join(ROOT, "scripts", "halfjoint")


def add_parser(sub):
    p = sub.add_parser(
        "batch-shot",
        help="one shot of a batch: bake/analyze into DIR/shots/NAME (skip when done)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="the batch's folder")
    p.add_argument("--name", help="the shot's folder name (default: the input's file name)")
    p.add_argument("--force", action="store_true", help="run even if the shot is done")
    p.add_argument("command_args", nargs=argparse.REMAINDER, metavar="-- COMMAND ...",
                   help="bake SCENE ... or analyze CLIP ... (without --out)")  # fmt: skip
    return p


def shot_paths(out: str, name: str) -> dict:
    out = os.path.abspath(out)
    return {
        "folder": os.path.join(out, "shots", name),
        "shots": os.path.join(out, "shots"),
        "log": os.path.join(out, "logs", f"{name}.log"),
        "run": os.path.join(out, "logs", f"{name}.run.json"),
    }


def read_shot_file(folder: str):
    try:
        with open(os.path.join(folder, SHOT_FILE)) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def is_done(folder: str, key: str) -> bool:
    """A finished folder of this key whose every listed file is there."""
    doc = read_shot_file(folder)
    if not doc or doc.get("key") != key:
        return False
    return all(os.path.isfile(os.path.join(folder, f)) for f in doc.get("files", ()))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_attempts(shots_dir: str, name: str) -> None:
    """Temporary folders of this shot left by dead processes of this host."""
    prefix = f".{name}{TMP_MARK}{socket.gethostname()}-"
    try:
        entries = os.listdir(shots_dir)
    except OSError:
        return
    for e in entries:
        if e.startswith(prefix):
            pid = e[len(prefix) :].split("-", 1)[0]
            if pid.isdigit() and not _pid_alive(int(pid)):
                shutil.rmtree(os.path.join(shots_dir, e), ignore_errors=True)


def _write_json_atomic(path: str, doc: dict) -> None:
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "w") as fh:
        json.dump(doc, fh, indent=2, sort_keys=True)
        fh.write("\n")
    os.replace(tmp, path)


def _watch_parent(proc, parent: int, tmp: str):
    """Kills the shot command's process group when our parent is gone (re-parented)."""
    while proc.poll() is None:
        if os.getppid() != parent:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            shutil.rmtree(tmp, ignore_errors=True)
            os._exit(137)
        time.sleep(0.3)


def _run_command(argv: list, log_path: str, tmp: str) -> int:
    """The shot command in its own process group, output appended to the log."""
    with open(log_path, "ab") as log:
        proc = subprocess.Popen(
            argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip
    threading.Thread(target=_watch_parent, args=(proc, os.getppid(), tmp), daemon=True).start()

    def forward(signum, _frame):
        try:
            os.killpg(proc.pid, signum)
        except ProcessLookupError:
            pass

    old = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        rc = proc.wait()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    return 128 - rc if rc < 0 else rc


def _move_into_place(done: str, folder: str, tmp: str, key: str) -> str:
    """Renames the finished ``done`` folder to ``folder``; "ok" or "ok (another attempt)"."""
    if os.path.isdir(folder):
        os.rename(folder, os.path.join(tmp, "previous"))
    try:
        os.rename(done, folder)
    except OSError:
        if is_done(folder, key):  # a concurrent attempt of the same shot got there first
            return "ok (another attempt)"
        raise
    return "ok"


def run_shot(out: str, name: str | None, command_args: list, force: bool = False) -> dict:
    """Runs (or skips) one shot; the result dict also printed as one JSON line."""
    if command_args[:1] == ["--"]:
        command_args = command_args[1:]
    if not command_args or command_args[0] not in ("bake", "analyze"):
        raise UsageError("give the shot's command after --: bake SCENE ... or "
                         "analyze CLIP ...")  # fmt: skip
    if "--out" in command_args or "--force" in command_args:
        raise UsageError("--out and --force belong before --, not to the command")
    try:
        ns = batch_key.parse_command(command_args)
    except SystemExit as exc:
        raise UsageError(f"bad shot command {command_args}") from exc
    src = batch_key.input_of(ns)
    if not os.path.isfile(src):
        raise UsageError(f"cannot read {src!r}: no such readable file")
    name = name or os.path.splitext(os.path.basename(src))[0]
    if not batch_plan.SHOT_NAME.fullmatch(name):
        raise UsageError(f"--name {name!r} must be letters, digits, . _ - (a folder)")
    paths = shot_paths(out, name)
    for d in (paths["shots"], os.path.dirname(paths["log"])):
        os.makedirs(d, exist_ok=True)
    t0 = time.time()
    digest = batch_key.file_sha256(src)
    key = batch_key.shot_key(ns, digest)
    result = {"shot": name, "task": ns.command, "input": src, "key": key,
              "host": socket.gethostname()}  # fmt: skip
    if not force and is_done(paths["folder"], key):
        return dict(result, status="skipped", exit_code=0, wall_s=0.0)
    remove_stale_attempts(paths["shots"], name)
    tmp = tempfile.mkdtemp(
        prefix=f".{name}{TMP_MARK}{socket.gethostname()}-{os.getpid()}-", dir=paths["shots"]
    )
    done = os.path.join(tmp, "out")
    argv = [sys.executable, HALFJOINT, *command_args, "--out", done]
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t0))
    with open(paths["log"], "a") as log:
        log.write(
            f"=== {started} shot {name}: host {socket.gethostname()} pid {os.getpid()} "
            f"parent {os.getppid()}\n=== halfjoint {' '.join(command_args)}\n"
        )
    try:
        rc = _run_command(argv, paths["log"], tmp)
        status = "failed"
        if rc == 0:
            files = sorted(os.listdir(done))
            doc = {
                "shot": name,
                "task": ns.command,
                "input": src,
                "input_sha256": digest,
                "options": batch_key.options_of(ns),
                "module_version": batch_key.module_version(),
                "key": key,
                "command": ["halfjoint", *command_args],
                "files": files,  # sizes and hashes go to the run record (timings vary)
            }
            sizes = {f: os.path.getsize(os.path.join(done, f)) for f in files}
            _write_json_atomic(os.path.join(done, SHOT_FILE), doc)
            status = _move_into_place(done, paths["folder"], tmp, key)
            result["files"] = sizes
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    wall = time.time() - t0
    result.update(status="ok" if status.startswith("ok") else "failed", exit_code=rc,
                  wall_s=round(wall, 3), started_utc=started, pid=os.getpid(),
                  parent=os.getppid())  # fmt: skip
    if rc != 0:
        result["error"] = last_error(paths["log"])
    _write_json_atomic(paths["run"], result)
    with open(paths["log"], "a") as log:
        log.write(f"=== {name}: {result['status']} (exit {rc}) in {wall:.1f} s\n")
    return result


def last_error(log_path: str) -> str:
    """The shot command's last 'error:' line in its log (its one-line message)."""
    try:
        with open(log_path, errors="replace") as fh:
            lines = [ln.strip() for ln in fh if "error:" in ln]
    except OSError:
        return ""
    return lines[-1] if lines else "see the log"


def run(args) -> int:
    result = run_shot(args.out, args.name, args.command_args, args.force)
    print(json.dumps(result, sort_keys=True), flush=True)
    return 0 if result["status"] != "failed" else (result["exit_code"] or 1)
