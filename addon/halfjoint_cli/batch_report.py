"""The batch report: ``DIR/batch.csv`` (one row per shot) and ``DIR/index.html``.

Both are made from what is on disk (each shot's ``summary.json``, ``shot.json`` and
``logs/NAME.run.json``), so a resumed batch reports its skipped shots too. The page is
static (no server, no network): the table sorts on a click of its header (numbers as
numbers, empty cells last), each row shows the shot's fatigue plot and its contact sheet
(``render --sheet``'s image when the shot folder has one, else the plot again). Both files
are written atomically (core/reports.write_reports).
"""

import csv
import html
import io
import json
import os

from halfjoint_fatigue.core import reports

COLUMNS = [
    "shot",
    "task",
    "input",
    "status",
    "frames",
    "n_frames",
    "simulated_s",
    "wall_s",
    "peak_fatigue",
    "most_fatigued",
    "time_to_exhaustion_s",
    "exhausted_first",
    "error",
    "folder",
]
TOP = 3  # half-joints named in "most_fatigued"
SHEET_NAMES = ("sheet.png", "contact_sheet.png", "review.png")  # first one present is shown


def _load(path):
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def _label(hj) -> str:
    return f"{hj['bone']} {hj['dof']}{hj['side']}"


def shot_row(out: str, shot, result: dict | None) -> dict:
    """One row of batch.csv: the shot's summary and its run's record.

    ``result`` is this run's (ok, skipped, done, failed) or None (not run now: then the last
    attempt's record in logs/ says whether it failed, and a folder says it is done).
    """
    folder = os.path.join(out, "shots", shot.name)
    last = _load(os.path.join(out, "logs", f"{shot.name}.run.json")) or {}
    summary = _load(os.path.join(folder, "summary.json"))
    status = (result or {}).get("status")
    if status is None:
        status = "done" if summary else ("failed" if last.get("status") == "failed" else "not run")
    row = dict.fromkeys(COLUMNS, "")
    row.update(shot=shot.name, task=shot.task, input=shot.input, status=status)
    # The wall time of the run that made the outputs (or of the failed attempt).
    row["wall_s"] = f"{last['wall_s']:.1f}" if "wall_s" in last else ""
    if status == "failed":
        row["error"] = (result or last).get("error", "")
        return row
    if summary is None:
        return row
    row["folder"] = os.path.relpath(folder, out)
    fr = summary.get("frames") or []
    row["frames"] = f"{fr[0]}:{fr[1]}" if len(fr) == 2 else ""
    row["n_frames"] = summary.get("n_frames", "")
    row["simulated_s"] = f"{summary.get('simulated_time_s', 0.0):.6g}"
    hjs = sorted(summary.get("half_joints", []), key=lambda h: -h["peak_fatigue"])
    if hjs:
        row["peak_fatigue"] = f"{hjs[0]['peak_fatigue']:.4g}"
        row["most_fatigued"] = "; ".join(f"{_label(h)} {h['peak_fatigue']:.3g}" for h in hjs[:TOP])
    hit = [h for h in hjs if h.get("time_to_exhaustion_s") is not None]
    if hit:
        first = min(hit, key=lambda h: h["time_to_exhaustion_s"])
        row["time_to_exhaustion_s"] = f"{first['time_to_exhaustion_s']:.6g}"
        row["exhausted_first"] = _label(first)
    return row


def csv_text(rows: list) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>halfjoint batch: {title}</title>
<style>
body {{ font: 14px sans-serif; margin: 1em; }}
table {{ border-collapse: collapse; }}
th, td {{ border: 1px solid #bbb; padding: 3px 6px; vertical-align: top; }}
th {{ background: #eee; cursor: pointer; user-select: none; white-space: nowrap; }}
th[aria-sort=ascending]::after {{ content: " \\25B2"; }}
th[aria-sort=descending]::after {{ content: " \\25BC"; }}
td.failed {{ color: #b00; font-weight: bold; }}
img {{ width: 240px; display: block; }}
</style></head><body>
<h1>halfjoint batch</h1>
<p>{summary}. Click a column's header to sort by it (again: the other way).
The rows are DIR/batch.csv's.</p>
<table id="shots"><thead><tr>{head}</tr></thead>
<tbody>
{body}
</tbody></table>
<script>
// Sort by a column: numbers as numbers, text as text, empty cells always last.
function sortBy(th) {{
  const table = document.getElementById("shots");
  const col = Array.prototype.indexOf.call(th.parentNode.children, th);
  const dir = th.getAttribute("aria-sort") === "ascending" ? -1 : 1;
  for (const h of th.parentNode.children) h.removeAttribute("aria-sort");
  th.setAttribute("aria-sort", dir === 1 ? "ascending" : "descending");
  const body = table.tBodies[0];
  const rows = Array.from(body.rows);
  const value = r => r.cells[col].getAttribute("data-v");
  rows.sort((a, b) => {{
    const x = value(a), y = value(b);
    if (x === "" || y === "") return (x === "") - (y === "");
    const nx = Number(x), ny = Number(y);
    const c = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : x.localeCompare(y);
    return dir * c;
  }});
  for (const r of rows) body.appendChild(r);
}}
for (const th of document.querySelectorAll("#shots th[data-sort]"))
  th.addEventListener("click", () => sortBy(th));
</script>
</body></html>
"""

SHOWN = ["shot", "task", "status", "frames", "n_frames", "simulated_s", "wall_s", "peak_fatigue",
         "most_fatigued", "time_to_exhaustion_s", "exhausted_first", "error"]  # fmt: skip


def _images(out: str, row: dict) -> tuple:
    if not row["folder"]:
        return "", ""
    folder = os.path.join(out, row["folder"])
    plot = f"{row['folder']}/fatigue.png"
    sheet = next((n for n in SHEET_NAMES if os.path.isfile(os.path.join(folder, n))), None)
    sheet = f"{row['folder']}/{sheet}" if sheet else plot

    def img(rel, alt):
        r = html.escape(rel, quote=True)
        return f'<a href="{r}"><img src="{r}" alt="{html.escape(alt)}"></a>'

    return img(plot, f"{row['shot']} fatigue"), img(sheet, f"{row['shot']} contact sheet")


def html_text(out: str, rows: list) -> str:
    head = (
        "".join(
            f'<th data-sort data-key="{c}">{html.escape(c.replace("_", " "))}</th>' for c in SHOWN
        )
        + "<th>plot</th><th>contact sheet</th>"
    )
    body = []
    for row in rows:
        cells = []
        for c in SHOWN:
            v = str(row[c])
            cls = ' class="failed"' if c == "status" and v == "failed" else ""
            cells.append(f'<td data-v="{html.escape(v, quote=True)}"{cls}>{html.escape(v)}</td>')
        plot, sheet = _images(out, row)
        body.append(f"<tr>{''.join(cells)}<td>{plot}</td><td>{sheet}</td></tr>")
    counts = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    summary = f"{len(rows)} shots: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    return _PAGE.format(
        title=html.escape(os.path.basename(out)),
        summary=html.escape(summary),
        head=head,
        body="\n".join(body),
    )


def write(out: str, shots: list, results: dict) -> list:
    """batch.csv and index.html for ``shots`` (results: name -> this run's result):
    (their paths, the rows)."""
    rows = [shot_row(out, s, results.get(s.name)) for s in shots]

    def put(text):
        def w(path):
            with open(path, "w", encoding="utf-8", newline="") as fh:
                fh.write(text)

        return w

    paths = reports.write_reports(
        out,
        {"batch.csv": put(csv_text(rows)), "index.html": put(html_text(out, rows))},
        force=True,
    )
    return [paths["batch.csv"], paths["index.html"]], rows
