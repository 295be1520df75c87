"""The Flamenco job type compiles to the very per-shot commands the batch runs itself.

Flamenco's Manager runs job types in its own JavaScript engine with ``author`` and ``job``
objects; here Node runs the file with stand-ins that record the tasks, and the commands
are compared with ``halfjoint batch``'s own (batch.shot_command) for the same shots.
"""

import json
import os
import shutil
import subprocess

import pytest
from conftest import BVH, ROOT, SCENES
from halfjoint_cli import batch, batch_plan

JOB_TYPE = os.path.join(ROOT, "scripts", "farm", "flamenco", "halfjoint_batch.js")
HARNESS = """
const fs = require("fs");
const tasks = [];
global.author = {
  Task: (name, type) => { const t = {name, type, commands: [], deps: []};
    t.addCommand = c => t.commands.push(c); t.addDependency = d => t.deps.push(d.name);
    return t; },
  Command: (type, params) => ({type, params}),
};
eval(fs.readFileSync(process.argv[1], "utf8") + "\\nglobal.compileJob = compileJob;");
const job = {settings: JSON.parse(process.argv[2]), addTask: t => tasks.push(t)};
try { compileJob(job); } catch (e) { console.log(JSON.stringify({error: String(e)})); process.exit(0); }
console.log(JSON.stringify(tasks));
"""


def _compile(settings):
    node = shutil.which("node") or shutil.which("nodejs")
    if node is None:
        pytest.skip("no node on PATH to run the Flamenco job type's JavaScript")
    r = subprocess.run([node, "-e", HARNESS, JOB_TYPE, json.dumps(settings)],
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_flamenco_tasks_run_the_batch_shot_command(tmp_path):
    hj = os.path.join(ROOT, "scripts", "halfjoint")
    out = str(tmp_path / "farm")
    scene, clip = f"{SCENES}/arm_lift.blend", f"{BVH}/01_01.bvh"
    tasks = _compile({"halfjoint": hj, "out": out, "shots": f"{scene}@40:70; {clip}",
                      "options": "", "force": False})  # fmt: skip
    assert [t["name"] for t in tasks] == ["shot-arm_lift", "shot-01_01", "report"]
    expected = [
        batch.shot_command(out, s, force=False, python=None)  # as on a Dask worker
        for s in (
            batch_plan.make_shot("a", scene, ROOT, frames="40:70")[0],
            batch_plan.make_shot("b", clip, ROOT)[0],
        )
    ]
    for t, argv in zip(tasks[:2], expected, strict=True):
        (cmd,) = t["commands"]
        assert cmd["type"] == "exec" and [cmd["params"]["exe"], *cmd["params"]["args"]] == argv
    report = tasks[2]
    assert report["deps"] == ["shot-arm_lift", "shot-01_01"]
    assert report["commands"][0]["params"]["args"] == ["batch", "--out", out, "--report-only"]


def test_flamenco_refuses_two_shots_of_one_name():
    r = _compile({"halfjoint": "hj", "out": "/o", "shots": "/a/x.blend;/b/x.blend",
                  "options": "", "force": False})  # fmt: skip
    assert "two shots named x" in r["error"]
