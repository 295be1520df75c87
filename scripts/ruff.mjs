#!/usr/bin/env node
// A small command line around Ruff's official WebAssembly build (npm package
// @astral-sh/ruff-wasm-nodejs), since Debian 12 has no ruff package. scripts/format.sh
// installs the package and calls this; by hand:
//
//   HALFJOINT_RUFF_PREFIX=DIR HALFJOINT_RUFF_SETTINGS=JSON node scripts/ruff.mjs format [--check] FILE...
//   HALFJOINT_RUFF_PREFIX=DIR HALFJOINT_RUFF_SETTINGS=JSON node scripts/ruff.mjs check FILE...  (lint, no fixes)
//   HALFJOINT_RUFF_PREFIX=DIR node scripts/ruff.mjs version
//
// DIR is an npm --prefix holding node_modules/@astral-sh/ruff-wasm-nodejs; JSON is the
// [tool.ruff] table of the checkout's pyproject.toml (scripts/format.sh reads it with
// Python's tomllib). Exit code: 0 ok, 1 files need formatting or lint findings, 2 usage or
// settings errors.

import fs from "node:fs";
import path from "node:path";
import { createRequire } from "node:module";

function die(msg) {
  process.stderr.write(`ruff.mjs: ${msg}\n`);
  process.exit(2);
}

// The [tool.ruff] settings as JSON in HALFJOINT_RUFF_SETTINGS: scripts/format.sh reads them
// from pyproject.toml with Python's tomllib (a maintained TOML parser) and hands them over.
function ruffSettings() {
  const json = process.env.HALFJOINT_RUFF_SETTINGS;
  if (json === undefined) die("HALFJOINT_RUFF_SETTINGS is not set (run scripts/format.sh)");
  try {
    return JSON.parse(json);
  } catch (e) {
    die(`HALFJOINT_RUFF_SETTINGS is not JSON: ${e.message}`);
  }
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

const settings = ruffSettings();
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
