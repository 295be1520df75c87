"""The shots of a batch: from input files or a manifest (CSV or JSON), every row checked first.

A shot is one per-shot command: ``halfjoint bake SCENE ...`` for a ``.blend`` scene or
``halfjoint analyze CLIP ...`` for a motion clip (``.bvh``/``.fbx``; a ``.blend`` is analysed
only when a manifest says ``task = analyze``), with its frame range and settings. Every
problem of every row (a missing file, a bad frame range, an unknown setting, a bad value, two
shots of one name) is collected and reported together, with the row's number, before any
shot runs (``PlanError``).

Manifest rows: ``input`` (required; relative to the manifest's folder), ``task`` (``bake`` or
``analyze``; default from the file's type), ``frames`` (``A:B``, core/frame_range.py's
grammar), ``name`` (the shot's folder; default the file's name without extension), and
settings: in CSV one column per setting (an empty cell is "not set"), in JSON a ``settings``
object. Settings are the per-shot command's options without the dashes (``time_scale`` or
``time-scale``): the values are checked by that command's own argument parser.
"""

import argparse
import contextlib
import csv
import functools
import io
import json
import os
import re
from dataclasses import dataclass, field

from halfjoint_fatigue.core import frame_range

TASKS = ("bake", "analyze")
CLIP_TYPES = (".bvh", ".fbx")  # analysed by default; a .blend is baked by default
MANIFEST_TYPES = (".csv", ".json")
# Options of the per-shot commands that are not manifest settings: the batch's own (--out,
# --frames, --force) and those writing outside the shot's folder (bake --save, analyze
# --video). Every other option of bake and analyze is a setting, as the command defines it.
NOT_SETTINGS = ("help", "out", "frames", "force", "save", "video", "video_seconds")
TRUE, FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off")


@functools.cache
def task_options(task: str) -> dict:
    """{setting name: its argparse action} of ``halfjoint TASK`` (bake or analyze)."""
    from .main import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {
        a.dest: a
        for a in sub.choices[task]._actions
        if a.option_strings and a.dest not in NOT_SETTINGS
    }


RESERVED = ("input", "task", "frames", "name", "settings")
SHOT_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


class PlanError(ValueError):
    """Bad batch input: one line per problem, each naming its row (or file) and value."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


@dataclass
class Shot:
    name: str  # folder under DIR/shots
    task: str  # "bake" | "analyze"
    input: str  # absolute path
    frames: list | None = None  # [A, B] or None (the file's own)
    settings: dict = field(default_factory=dict)  # option name (underscores) -> text value
    where: str = ""  # "manifest.csv row 3" / "argument 2", for messages

    def command_args(self) -> list:
        """The per-shot command's arguments after ``halfjoint``, without ``--out``."""
        args = [self.task, self.input]
        if self.frames is not None:
            args += ["--frames", f"{self.frames[0]}:{self.frames[1]}"]
        options = task_options(self.task)
        for k in sorted(self.settings):
            flag, v = options[k].option_strings[-1], self.settings[k]
            if options[k].nargs == 0:  # an on/off flag (store_true): given or not
                args += [flag] if v is True or str(v).lower() in TRUE else []
            else:
                args += [flag, str(v)]
        return args


def _default_task(path: str) -> str:
    return "analyze" if os.path.splitext(path)[1].lower() in CLIP_TYPES else "bake"


def _check_values(shot: Shot, problems: list) -> None:
    """The settings' values through the per-shot command's own argument parser."""
    from .main import build_parser

    parser = build_parser()
    args = shot.command_args() + ["--out", "unused"]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            ns = parser.parse_args(args)
        except SystemExit:
            last = err.getvalue().strip().splitlines()[-1:] or ["bad settings"]
            problems.append(f"{shot.where}: {last[0].split('error: ', 1)[-1]}")
            return
    shot.settings = {k: getattr(ns, k) for k in shot.settings}  # typed values (a flag: bool)


def make_shot(where, input_text, base_dir, task=None, frames=None, name=None, settings=None):
    """A checked Shot, or (None, problems)."""
    problems = []
    settings = dict(settings or {})
    path = os.path.abspath(os.path.join(base_dir, os.path.expanduser(str(input_text or ""))))
    if not input_text or not str(input_text).strip():
        problems.append(f"{where}: no input file")
    elif not os.path.isfile(path) or not os.access(path, os.R_OK):
        problems.append(f"{where}: input {input_text!r}: no such readable file ({path})")
    task = (task or "").strip() or _default_task(path)
    if task not in TASKS:
        problems.append(f"{where}: unknown task {task!r} (expected bake or analyze)")
        return None, problems
    r = None
    if frames not in (None, ""):
        try:
            r = list(frame_range.parse(str(frames), "frames"))
        except frame_range.FrameRangeError as exc:
            problems.append(f"{where}: {exc}")
    clean = {}
    options = task_options(task)
    for k, v in settings.items():
        key = str(k).strip().replace("-", "_")
        if key not in options:
            problems.append(
                f"{where}: unknown setting {k!r} for {task} (known: {', '.join(options)})"
            )
        elif v is not None and str(v).strip() != "":
            clean[key] = v if isinstance(v, bool) else str(v).strip()
            flag = options[key].nargs == 0
            if flag and not (isinstance(v, bool) or clean[key].lower() in TRUE + FALSE):
                problems.append(f"{where}: setting {k!r} is on or off (true/false), got {v!r}")
    if isinstance(clean.get("guards"), bool):
        clean["guards"] = "on" if clean["guards"] else "off"
    name = (name or "").strip() or os.path.splitext(os.path.basename(path))[0]
    if not SHOT_NAME.fullmatch(name):
        problems.append(f"{where}: shot name {name!r} must be letters, digits, . _ - (a folder)")
    shot = Shot(name, task, path, r, clean, where)
    _check_values(shot, problems)  # a bad frame range is left out of it (r is None)
    return (shot if not problems else None), problems


def _csv_rows(path):
    """[(where, row, problem)]: a row is named by its line in the file, as a spreadsheet
    numbers it (the header is row 1); an empty cell is a setting not given."""
    label = os.path.basename(path)
    with open(path, newline="", encoding="utf-8-sig") as fh:
        reader = csv.reader(fh)
        rows = [(reader.line_num, r) for r in reader if any(c.strip() for c in r)]
    if not rows:
        raise PlanError([f"{label}: empty manifest (expected a header row with 'input')"])
    header = [h.strip() for h in rows[0][1]]
    if "input" not in header:
        raise PlanError([f"{label} row {rows[0][0]}: the header has no 'input' column: {header}"])
    known = set(RESERVED) | {k for t in TASKS for k in task_options(t)}
    unknown = [h for h in header if h.replace("-", "_") not in known]
    if unknown:
        raise PlanError([
            f"{label} row {rows[0][0]}: unknown column(s) {unknown} (settings: "
            f"bake {', '.join(task_options('bake'))}; analyze {', '.join(task_options('analyze'))})"
        ])  # fmt: skip
    out = []
    for line, row in rows[1:]:
        where = f"{label} row {line}"
        if len(row) > len(header):
            out.append((where, None, f"{len(row)} cells for {len(header)} columns"))
            continue
        cells = dict(zip(header, (c.strip() for c in row), strict=False))
        settings = {k: v for k, v in cells.items() if k not in RESERVED and v != ""}
        out.append((where, dict(cells, settings=settings), None))
    return out


def _json_rows(path):
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError) as exc:
        raise PlanError([f"{path}: not a JSON manifest: {exc}"]) from None
    if isinstance(data, dict):
        data = data.get("shots")
    if not isinstance(data, list):
        raise PlanError([f'{path}: expected a list of shots (or {{"shots": [...]}})'])
    out = []
    for n, row in enumerate(data, start=1):
        n = f"{os.path.basename(path)} shot {n}"
        if not isinstance(row, dict):
            out.append((n, None, "a shot must be an object with 'input'"))
            continue
        extra = [k for k in row if k not in RESERVED]
        settings = row.get("settings") or {}
        if not isinstance(settings, dict):
            out.append((n, None, "'settings' must be an object"))
            continue
        if extra:
            out.append((n, None, f"unknown field(s) {extra} (settings go in 'settings')"))
            continue
        out.append((n, row, None))
    return out


def read_manifest(path: str) -> tuple:
    """(shots, problems) of one manifest file."""
    rows = _csv_rows(path) if path.lower().endswith(".csv") else _json_rows(path)
    base = os.path.dirname(os.path.abspath(path))
    shots, problems = [], []
    for where, row, bad in rows:
        if bad:
            problems.append(f"{where}: {bad}")
            continue
        frames = row.get("frames")
        if isinstance(frames, list) and len(frames) == 2:
            frames = f"{frames[0]}:{frames[1]}"
        shot, probs = make_shot(
            where, row.get("input"), base, row.get("task"), frames, row.get("name"),
            row.get("settings"),
        )  # fmt: skip
        problems += probs
        if shot is not None:
            shots.append(shot)
    return shots, problems


def plan(inputs: list) -> list:
    """Every shot of the command line's inputs (files and manifests), or PlanError."""
    shots, problems = [], []
    for i, text in enumerate(inputs, start=1):
        path = os.path.abspath(text)
        if os.path.splitext(path)[1].lower() in MANIFEST_TYPES:
            if not os.path.isfile(path):
                problems.append(f"manifest {text!r}: no such file")
                continue
            s, p = read_manifest(path)
        else:
            shot, p = make_shot(f"argument {i}", text, os.getcwd())
            s = [shot] if shot else []
        shots += s
        problems += p
    seen = {}
    for s in shots:
        if s.name in seen:
            problems.append(
                f"{s.where}: shot name {s.name!r} is also {seen[s.name]}'s: give one a 'name'"
            )
        else:
            seen[s.name] = s.where
    if problems:
        raise PlanError(problems)
    if not shots:
        raise PlanError(["no shots: give .blend scenes, motion clips or a manifest"])
    return shots


def from_folder(out: str) -> list:
    """The shots a batch folder knows of: its finished shot folders (shot.json) and the
    attempts recorded in logs/ (NAME.run.json), for a report of work done elsewhere (a
    farm running ``batch-shot`` per task)."""
    found = {}
    logs = os.path.join(out, "logs")
    for e in sorted(os.listdir(logs)) if os.path.isdir(logs) else []:
        if e.endswith(".run.json"):
            try:
                with open(os.path.join(logs, e)) as fh:
                    doc = json.load(fh)
                found[doc["shot"]] = Shot(doc["shot"], doc["task"], doc.get("input", ""))
            except (OSError, ValueError, KeyError):
                continue
    shots_dir = os.path.join(out, "shots")
    for e in sorted(os.listdir(shots_dir)) if os.path.isdir(shots_dir) else []:
        try:
            with open(os.path.join(shots_dir, e, "shot.json")) as fh:
                doc = json.load(fh)
            found[e] = Shot(e, doc["task"], doc["input"])
        except (OSError, ValueError, KeyError):
            continue
    return [found[k] for k in sorted(found)]
