#!/usr/bin/env node
// A small command line around Ruff's official WebAssembly build (npm package
// @astral-sh/ruff-wasm-nodejs), since Debian 12 has no ruff package. scripts/format.sh
// installs the package and calls this; by hand:
//
//   HALFJOINT_RUFF_PREFIX=DIR node scripts/ruff.mjs format [--check] FILE...
//   HALFJOINT_RUFF_PREFIX=DIR node scripts/ruff.mjs check FILE...      (lint, no fixes)
//   HALFJOINT_RUFF_PREFIX=DIR node scripts/ruff.mjs version
//
// DIR is an npm --prefix holding node_modules/@astral-sh/ruff-wasm-nodejs. Settings come
// from the [tool.ruff] tables of the checkout's pyproject.toml (a small TOML subset:
// tables, key = string/number/bool/array). Exit code: 0 ok, 1 files need formatting or
// lint findings, 2 usage or parse errors.

import fs from "node:fs";
import path from "node:path";
import { createRequire } from "node:module";
import { fileURLToPath } from "node:url";

const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..");

function die(msg) {
  process.stderr.write(`ruff.mjs: ${msg}\n`);
  process.exit(2);
}

function stripComment(line) {
  let inStr = null;
  for (let i = 0; i < line.length; i++) {
    const c = line[i];
    if (inStr) {
      if (c === "\\" && inStr === '"') i++;
      else if (c === inStr) inStr = null;
    } else if (c === '"' || c === "'") inStr = c;
    else if (c === "#") return line.slice(0, i);
  }
  return line;
}

function tomlValue(text, where) {
  const json = text
    .trim()
    .replace(/'([^'\\]*)'/g, (_, s) => JSON.stringify(s))
    .replace(/,\s*\]/g, "]");
  try {
    return JSON.parse(json);
  } catch {
    die(`${where}: cannot read value ${text.trim()}`);
  }
}

// The [tool.ruff] tables of pyproject.toml as one nested object.
function ruffSettings(file) {
  const settings = {};
  if (!fs.existsSync(file)) return settings;
  let table = null;
  let pending = null;
  const lines = fs.readFileSync(file, "utf8").split("\n");
  lines.forEach((raw, n) => {
    const line = stripComment(raw);
    if (pending) {
      pending.text += "\n" + line;
      const open = (pending.text.match(/\[/g) || []).length;
      const close = (pending.text.match(/\]/g) || []).length;
      if (open <= close) {
        table[pending.key] = tomlValue(pending.text, pending.where);
        pending = null;
      }
      return;
    }
    const head = line.match(/^\s*\[([^\]]+)\]\s*$/);
    if (head) {
      const parts = head[1].trim().split(".").map((p) => p.trim().replace(/^"|"$/g, ""));
      if (parts[0] === "tool" && parts[1] === "ruff") {
        table = settings;
        for (const p of parts.slice(2)) table = table[p] ??= {};
      } else table = null;
      return;
    }
    if (!table || !line.trim()) return;
    const kv = line.match(/^\s*("?[A-Za-z0-9_.-]+"?)\s*=\s*(.*)$/);
    if (!kv) die(`${file}:${n + 1}: cannot read line: ${raw}`);
    const key = kv[1].replace(/^"|"$/g, "");
    const where = `${file}:${n + 1}`;
    const open = (kv[2].match(/\[/g) || []).length;
    const close = (kv[2].match(/\]/g) || []).length;
    if (open > close) pending = { key, text: kv[2], where };
    else table[key] = tomlValue(kv[2], where);
  });
  if (pending) die(`${pending.where}: unterminated array`);
  return settings;
}

function loadRuff() {
  const prefix = process.env.HALFJOINT_RUFF_PREFIX;
  if (!prefix) die("HALFJOINT_RUFF_PREFIX is not set (run scripts/format.sh)");
  const require = createRequire(path.join(path.resolve(prefix), "package.json"));
  try {
    return require("@astral-sh/ruff-wasm-nodejs");
  } catch (e) {
    die(`cannot load @astral-sh/ruff-wasm-nodejs from ${prefix}: ${e.message}`);
  }
}

const [cmd, ...rest] = process.argv.slice(2);
if (!cmd) die("usage: ruff.mjs format [--check] FILE... | check FILE... | version");
const ruff = loadRuff();
if (cmd === "version") {
  console.log(`ruff ${ruff.Workspace.version()} (wasm)`);
  process.exit(0);
}

const settings = ruffSettings(path.join(ROOT, "pyproject.toml"));
// File selection is done by the caller; the wasm workspace has no file tree.
for (const k of ["exclude", "extend-exclude", "include", "extend-include", "force-exclude"]) {
  delete settings[k];
}
let workspace;
try {
  workspace = new ruff.Workspace(settings, ruff.PositionEncoding.Utf8);
} catch (e) {
  die(`bad [tool.ruff] settings in pyproject.toml: ${e}`);
}

const check = rest.includes("--check");
const files = rest.filter((a) => a !== "--check");
let bad = 0;
let errors = 0;
for (const file of files) {
  const src = fs.readFileSync(file, "utf8");
  if (cmd === "format") {
    let out;
    try {
      out = workspace.format(src);
    } catch (e) {
      process.stderr.write(`error: ${file}: ${e}\n`);
      errors++;
      continue;
    }
    if (out !== src) {
      bad++;
      if (check) console.log(`would reformat: ${file}`);
      else {
        fs.writeFileSync(file, out);
        console.log(`reformatted: ${file}`);
      }
    }
  } else if (cmd === "check") {
    for (const d of workspace.check(src)) {
      bad++;
      const at = d.start_location;
      console.log(`${file}:${at.row}:${at.column}: ${d.code ?? "error"} ${d.message}`);
    }
  } else die(`unknown command ${cmd}`);
}
if (cmd === "format") {
  const verb = check ? "would be reformatted" : "reformatted";
  console.log(`ruff format: ${files.length} file(s), ${bad} ${verb}, ${errors} error(s)`);
  process.exit(errors ? 2 : check && bad ? 1 : 0);
}
console.log(`ruff check: ${files.length} file(s), ${bad} finding(s)`);
process.exit(bad ? 1 : 0);
