"""The 4-shot batch for real: locally (killed and resumed), on a Dask cluster on localhost
(one worker killed while it holds a shot), the outputs compared byte for byte, a failing
shot, ``--force``, and the report in a real headless Chromium.

Cost here (2 shared cores): ~4 min, most of it Blender starting 10 times.
"""

import csv
import glob
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time

import pytest
from conftest import (
    BVH,
    HALFJOINT,
    ROOT,
    SCENES,
    SHOT_NAMES,
    halfjoint,
    module_built,
    write_manifest,
)
from halfjoint_cli import batch_outputs

pytestmark = pytest.mark.skipif(
    not module_built(), reason="the compiled module is not built (bash scripts/build.sh)"
)
HEADER = re.compile(r"^=== \S+ shot (\S+): host \S+ pid (\d+) parent (\d+)$", re.M)


def _attempts(out, name):
    """[(shot command pid, its parent's pid)] of each attempt, from the shot's log."""
    path = os.path.join(out, "logs", f"{name}.log")
    if not os.path.exists(path):
        return []
    with open(path) as fh:
        return [(int(p), int(pp)) for n, p, pp in HEADER.findall(fh.read()) if n == name]


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is dead too
    with open(f"/proc/{pid}/stat") as fh:
        return fh.read().split(")")[-1].split()[0] != "Z"


def _wait_gone(pid, timeout=20.0):
    deadline = time.time() + timeout
    while _alive(pid) and time.time() < deadline:
        time.sleep(0.2)
    return not _alive(pid)


def _batch_popen(*args):
    env = dict(os.environ, HALFJOINT_BUILD=os.environ.get("HALFJOINT_BUILD",
               os.path.join(ROOT, "build")))  # fmt: skip
    return subprocess.Popen(
        [sys.executable, HALFJOINT, "batch", *args], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The local run, killed (SIGKILL) after its first shot and resumed with --jobs 2."""
    base = tmp_path_factory.mktemp("local")
    manifest = write_manifest(str(base))
    out = str(base / "L")
    p = _batch_popen(manifest, "--out", out, "--jobs", "1")
    first = p.stdout.readline()
    assert first.startswith("halfjoint batch: 4 shot(s)"), first + p.stderr.read()
    line = p.stdout.readline()
    m = re.match(r"\[1/4\] (\S+): ok in ", line)
    assert m, line + p.stderr.read()
    done_first = m.group(1)
    # the second shot is starting or running now: its shot command sees its parent die
    deadline = time.time() + 60
    while time.time() < deadline and not any(
        _attempts(out, n) for n in SHOT_NAMES if n != done_first
    ):
        time.sleep(0.2)
    p.send_signal(signal.SIGKILL)
    p.wait()
    running = [n for n in SHOT_NAMES if n != done_first and _attempts(out, n)]
    assert len(running) == 1, running
    orphan = _attempts(out, running[0])[-1][0]
    assert _wait_gone(orphan), "the killed batch's shot command is still running"
    time.sleep(1.0)  # its rmtree of the unfinished attempt
    assert not glob.glob(os.path.join(out, "shots", ".*")), os.listdir(os.path.join(out, "shots"))
    assert sorted(os.listdir(os.path.join(out, "shots"))) == [done_first]

    r = halfjoint("batch", manifest, "--out", out, "--jobs", "2")
    assert r.returncode == 0, r.stdout + r.stderr
    return {"out": out, "manifest": manifest, "resume": r.stdout, "first": done_first,
            "interrupted": running[0]}  # fmt: skip


def test_a_killed_batch_resumes_where_it_stopped(local):
    lines = local["resume"].splitlines()
    assert f"[1/4] {local['first']}: skipped" in "\n".join(lines), local["resume"]
    ran = [ln for ln in lines if re.match(r"\[\d/4\] \S+: ok in ", ln)]
    assert len(ran) == 3, local["resume"]
    assert re.search(r"\|#{20}\| 100% elapsed \S+ done$", lines[-4]), lines[-4]
    assert re.search(r"ETA \d+", "\n".join(ran[:-1])), ran
    # the interrupted shot was started twice, each attempt in the log
    assert len(_attempts(local["out"], local["interrupted"])) == 2
    assert sorted(os.listdir(os.path.join(local["out"], "shots"))) == SHOT_NAMES


def test_done_shots_are_skipped_and_force_redoes_one(local, tmp_path):
    out = local["out"]
    r = halfjoint("batch", local["manifest"], "--out", out, timeout=300)
    assert r.returncode == 0 and r.stdout.count(": skipped") == 4, r.stdout + r.stderr
    before = batch_outputs.shot_files(os.path.join(out, "shots", "01_01"))
    one = write_manifest(str(tmp_path), f"input,frames,step\n{BVH}/01_01.bvh,1:120,2\n")
    r = halfjoint("batch", one, "--out", out, "--force")
    assert r.returncode == 0 and "[1/1] 01_01: ok in" in r.stdout, r.stdout + r.stderr
    assert len(_attempts(out, "01_01")) == 2
    assert batch_outputs.shot_files(os.path.join(out, "shots", "01_01")) == before
    r = halfjoint("batch", one, "--out", out, "--report-only")
    assert r.returncode == 0 and "[1/1] 01_01: done" in r.stdout, r.stdout
    # another setting is another shot (another key): not done, so not reported as done
    other = write_manifest(str(tmp_path), f"input,frames,step\n{BVH}/01_01.bvh,1:120,3\n")
    r = halfjoint("batch", other, "--out", out, "--report-only")
    assert r.returncode == 1 and "[1/1] 01_01: not run" in r.stdout, r.stdout
    halfjoint("batch", local["manifest"], "--out", out, "--report-only")  # the 4-shot report


def test_a_failing_shot_is_reported_and_the_others_go_on(local, tmp_path):
    text = open(local["manifest"]).read() + (
        f"{SCENES}/box_lift.blend,bake,26:30,,\n"  # same file, another name below
    )
    text = text.replace(
        "input,task,frames,time_scale,step", "input,task,frames,time_scale,step,armature,name"
    )
    rows = text.splitlines()
    rows = [rows[0]] + [r + ",," for r in rows[1:-1]] + [rows[-1] + ",NoSuchRig,box_bad"]
    m = write_manifest(str(tmp_path), "\n".join(rows) + "\n")
    r = halfjoint("batch", m, "--out", local["out"])
    assert r.returncode == 1, r.stdout + r.stderr
    assert r.stdout.count(": skipped") == 4
    assert (
        "box_bad: failed (exit 2): halfjoint bake: error: no armature named 'NoSuchRig'" in r.stdout
    )
    assert "1 failed: box_bad" in r.stdout
    with open(os.path.join(local["out"], "batch.csv")) as fh:
        rows = {row["shot"]: row for row in csv.DictReader(fh)}
    assert rows["box_bad"]["status"] == "failed" and "NoSuchRig" in rows["box_bad"]["error"]
    assert not os.path.exists(os.path.join(local["out"], "shots", "box_bad"))  # fmt: skip
    # the report of the folder as it is (a farm's last task) keeps the failure
    r = halfjoint("batch", "--out", local["out"], "--report-only", timeout=300)
    assert r.returncode == 1 and "1 failed: box_bad" in r.stdout, r.stdout + r.stderr
    # and the 4-shot report again, for the tests below
    r = halfjoint("batch", local["manifest"], "--out", local["out"], timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr


def test_batch_csv_rows_are_the_shots_summaries(local):
    with open(os.path.join(local["out"], "batch.csv")) as fh:
        rows = list(csv.DictReader(fh))
    assert [r["shot"] for r in rows] == ["arm_lift", "box_lift", "overhead_hold", "01_01"]
    frames = {"arm_lift": "40:70", "box_lift": "26:40", "overhead_hold": "60:90"}
    for row in rows:
        with open(os.path.join(local["out"], row["folder"], "summary.json")) as fh:
            s = json.load(fh)
        hjs = sorted(s["half_joints"], key=lambda h: -h["peak_fatigue"])
        assert float(row["peak_fatigue"]) == pytest.approx(hjs[0]["peak_fatigue"], rel=1e-3)
        top = [f"{h['bone']} {h['dof']}{h['side']}" for h in hjs[:3]]
        assert [t.rsplit(" ", 1)[0] for t in row["most_fatigued"].split("; ")] == top
        hit = [h["time_to_exhaustion_s"] for h in hjs if h["time_to_exhaustion_s"] is not None]
        assert row["time_to_exhaustion_s"] == (f"{min(hit):.6g}" if hit else "")
        assert int(row["n_frames"]) == s["n_frames"]
        if row["shot"] in frames:  # a bake: every frame of the range
            a, b = map(int, frames[row["shot"]].split(":"))
            assert row["frames"] == frames[row["shot"]] and s["n_frames"] == b - a + 1
    clip = rows[-1]  # 1 s at 120 Hz, every 2nd frame: 60 frames
    assert clip["n_frames"] == "60" and clip["task"] == "analyze"
    # The ceiling job at 2000 simulated s per animation second (31 frames: 43 simulated
    # minutes): the right arm, which holds the drill up, gives out (sample_scenes/README.md:
    # the right shoulder flexors reach exhaustion, the left shoulder stays fresh). Which of
    # its muscle groups goes first is the fatigue-aware IK's choice: as the shoulder flexors
    # tire, the guards move load to the elbow flexors, so either may be first here.
    oh = rows[2]
    assert oh["exhausted_first"].split(" ")[0] in ("DEF-upper_arm.R", "DEF-forearm.R"), oh
    assert not any(part.startswith("DEF-upper_arm.L") for part in oh["most_fatigued"].split("; "))


# --- Dask on localhost -----------------------------------------------------------------


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker`` processes (one thread each, no nanny: a
    killed worker stays dead, as a crashed machine does), stopped afterwards."""
    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        pytest.skip(f"Dask distributed cannot be imported ({exc}): apt-get install "
                    "python3-distributed (scripts/setup.sh installs it)")  # fmt: skip
    dask = shutil.which("dask")
    if dask is None:
        pytest.skip("no `dask` command on PATH (Debian's python3-distributed provides it)")
    logs = tmp_path_factory.mktemp("dask")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = []

    def start(name, argv):
        log = open(logs / f"{name}.log", "w")
        procs.append(subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                      cwd=str(logs)))  # fmt: skip
        return procs[-1]

    start(
        "scheduler",
        [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
    )
    workers = [
        start(
            n,
            [dask, "worker", addr, "--nthreads", "1", "--no-nanny", "--name", n, "--no-dashboard"],
        )  # fmt: skip
        for n in ("worker-a", "worker-b")
    ]
    from distributed import Client

    deadline = time.time() + 120
    client = None
    while time.time() < deadline:
        try:
            client = client or Client(addr, timeout="5s")
            if len(client.scheduler_info()["workers"]) == 2:
                break
        except OSError:
            pass
        time.sleep(0.5)
    else:
        pytest.fail(f"the local Dask cluster did not come up: see {logs}")
    client.close()
    yield {"address": addr, "workers": workers, "logs": str(logs)}
    for p in reversed(procs):
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    assert all(p.poll() is not None for p in procs)


def test_dask_batch_is_byte_identical_and_survives_a_killed_worker(local, dask_cluster, tmp_path):
    out = str(tmp_path / "D")
    pids = {p.pid: p for p in dask_cluster["workers"]}
    p = _batch_popen(local["manifest"], "--out", out, "--engine", "dask",
                     "--scheduler", dask_cluster["address"])  # fmt: skip
    # Wait until a worker holds a shot (its shot command's log names the worker's pid).
    victim = shot = None
    deadline = time.time() + 120
    while victim is None and time.time() < deadline and p.poll() is None:
        for n in SHOT_NAMES:
            if os.path.exists(os.path.join(out, "logs", f"{n}.log")):
                att = _attempts(out, n)
                if att and att[0][1] in pids:
                    victim, shot, first_attempt = att[0][1], n, att[0][0]
                    break
        time.sleep(0.1)
    assert victim is not None, "no shot started on a worker"
    pids[victim].send_signal(signal.SIGKILL)
    pids[victim].wait()
    stdout, stderr = p.communicate(timeout=900)
    assert p.returncode == 0, stdout + stderr
    assert "(2 worker(s))" in stdout and stdout.count(": ok in ") == 4, stdout
    # the killed worker's shot command and its Blender died with it...
    assert _wait_gone(first_attempt)
    # ...and the shot ran again, on the other worker
    att = _attempts(out, shot)
    survivor = next(pid for pid in pids if pid != victim)
    assert len(att) == 2 and att[1][1] == survivor, att
    with open(os.path.join(out, "logs", f"{shot}.run.json")) as fh:
        assert json.load(fh)["parent"] == survivor
    assert not glob.glob(os.path.join(out, "shots", ".*"))
    # Every output of every shot, byte for byte, as the local run wrote it (summary.json's
    # wall-clock timings masked: batch_outputs.TIMING_KEYS, the only exemption).
    for n in SHOT_NAMES:
        here = batch_outputs.shot_files(os.path.join(out, "shots", n))
        there = batch_outputs.shot_files(os.path.join(local["out"], "shots", n))
        assert sorted(here) == sorted(there), n
        for f in here:
            assert here[f] == there[f], f"{n}/{f} differs between the Dask and the local run"


def test_report_page_sorts_in_headless_chromium(local, tmp_path):
    from headless_chromium import Browser, find

    exe = find()
    if exe is None:
        pytest.skip("no chromium on PATH (apt-get install chromium; scripts/setup.sh does)")
    with open(os.path.join(local["out"], "batch.csv")) as fh:
        peaks = {r["shot"]: float(r["peak_fatigue"]) for r in csv.DictReader(fh)}
    b = Browser(exe)
    try:
        b.open("file://" + os.path.join(local["out"], "index.html"))
        order = "Array.from(document.querySelectorAll('#shots tbody tr')).map(r => r.cells[0].textContent)"
        assert b.eval(order) == ["arm_lift", "box_lift", "overhead_hold", "01_01"]
        # every plot and contact sheet loaded (a broken link has naturalWidth 0)
        widths = b.eval("Array.from(document.images).map(i => i.complete ? i.naturalWidth : -1)")
        assert len(widths) == 8 and all(w == 800 for w in widths), widths
        where = b.eval(
            "(() => { const r = document.querySelector('th[data-key=peak_fatigue]')"
            ".getBoundingClientRect(); return [r.x + r.width / 2, r.y + r.height / 2]; })()"
        )
        b.click(*where)
        assert b.eval(order) == sorted(peaks, key=peaks.get)
        b.click(*where)
        assert b.eval(order) == sorted(peaks, key=peaks.get, reverse=True)
        assert (
            b.eval("document.querySelector('th[data-key=peak_fatigue]').getAttribute('aria-sort')")
            == "descending"
        )
        shot = str(tmp_path / "index.png")
        b.screenshot(shot)
    finally:
        b.close()
    with open(shot, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    assert w >= 1000 and h >= 600, (w, h)
    keep = os.environ.get("HALFJOINT_BATCH_SCREENSHOT")
    if keep:
        os.replace(shot, keep)
