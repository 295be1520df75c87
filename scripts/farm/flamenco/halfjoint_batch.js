// Flamenco job type "halfjoint batch": one Flamenco task per shot, each running the same
// per-shot command as `scripts/halfjoint batch` does locally or on Dask
// (`halfjoint batch-shot --out DIR --name NAME -- bake SCENE ...`), then one report task
// (`halfjoint batch --out DIR --report-only`, which runs nothing) once every shot is done.
// Install: copy this file into the Manager's `scripts/` folder and restart it (docs/BATCH.md).
// DIR must be on storage every Worker sees at the same path (Flamenco's shared storage).

const JOB_TYPE = {
  label: "halfjoint batch",
  description: "Fatigue bakes (.blend) and mocap analyses (.bvh/.fbx), one task per shot",
  settings: [
    { key: "halfjoint", type: "string", subtype: "file_path", required: true,
      default: "/opt/halfjoint/scripts/halfjoint",
      description: "scripts/halfjoint of a checkout with the module built, on every Worker" },
    { key: "out", type: "string", subtype: "dir_path", required: true,
      description: "The batch folder (shared storage): shots/NAME, logs/, batch.csv, index.html" },
    { key: "shots", type: "string", required: true,
      description: "Shots separated by ';': INPUT or INPUT@A:B (frame range), e.g. " +
        "/proj/a.blend@1:240;/mocap/01_01.bvh" },
    { key: "options", type: "string", required: false, default: "",
      description: "Options given to every shot's command, e.g. --time-scale 12 (bake) " +
        "or --step 2 (analyze)" },
    { key: "force", type: "bool", required: false, default: false,
      description: "Redo shots whose outputs are already there" },
  ],
};

const CLIP_TYPES = [".bvh", ".fbx"];

function shotsOf(text) {
  const names = {};
  return text.split(";").map(s => s.trim()).filter(s => s.length > 0).map(spec => {
    const at = spec.lastIndexOf("@");
    const input = at > 0 ? spec.slice(0, at) : spec;
    const frames = at > 0 ? spec.slice(at + 1) : "";
    const base = input.split("/").pop();
    const dot = base.lastIndexOf(".");
    const ext = dot >= 0 ? base.slice(dot).toLowerCase() : "";
    let name = dot > 0 ? base.slice(0, dot) : base;
    if (names[name]) {
      throw `two shots named ${name} (${names[name]} and ${input}): rename one file`;
    }
    names[name] = input;
    return { input, frames, name, task: CLIP_TYPES.includes(ext) ? "analyze" : "bake" };
  });
}

function compileJob(job) {
  const s = job.settings;
  const options = (s.options || "").split(" ").filter(a => a.length > 0);
  const shotTasks = [];
  for (const shot of shotsOf(s.shots)) {
    const args = ["batch-shot", "--out", s.out, "--name", shot.name];
    if (s.force) args.push("--force");
    args.push("--", shot.task, shot.input);
    if (shot.frames) args.push("--frames", shot.frames);
    const task = author.Task(`shot-${shot.name}`, "misc");
    task.addCommand(author.Command("exec", { exe: s.halfjoint, args: args.concat(options) }));
    job.addTask(task);
    shotTasks.push(task);
  }
  const report = author.Task("report", "misc");
  report.addCommand(author.Command("exec", {
    exe: s.halfjoint, args: ["batch", "--out", s.out, "--report-only"],
  }));
  for (const t of shotTasks) report.addDependency(t);
  job.addTask(report);
}
