"""The lint stage: formatting, Python lint, shell lint and C++ static analysis; any finding fails.

  clang-format and ruff format   bash scripts/format.sh --check --lint (.clang-format,
  + ruff check                   pyproject.toml [tool.ruff]; ruff is its WebAssembly build)
  shellcheck                     scripts/*.sh and .ci/run (.shellcheckrc)
  clang-tidy                     every .cpp of native/ and bindings/ in the build's compile
                                 database, their headers through them (.clang-tidy), run by
                                 run-clang-tidy with one job per core

Every tool runs even when an earlier one found something; the note names each tool with
findings. clang-tidy needs the build stage's compile database (CMAKE_EXPORT_COMPILE_COMMANDS).
"""

from __future__ import annotations

import re
import shutil

from testing.runner import Context, Outcome, failed, log, passed

ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _format_and_ruff(ctx: Context) -> list[str]:
    rc, out = ctx.run(["bash", "scripts/format.sh", "--check", "--lint"], capture=True)
    found = []
    for tool, pattern in (
        ("clang-format", r"clang-format: \d+ file\(s\), (\d+) would be reformatted"),
        ("ruff format", r"ruff format: \d+ file\(s\), (\d+) would be reformatted"),
        ("ruff check", r"ruff check: \d+ file\(s\), (\d+) finding\(s\)"),
    ):
        m = re.search(pattern, out)
        if m is None:
            found.append(f"{tool}: did not run")
        elif int(m.group(1)):
            found.append(f"{tool}: {m.group(1)}")
    if rc != 0 and not found:
        found.append(f"scripts/format.sh: exit code {rc}")
    return found


def _shellcheck(ctx: Context) -> list[str]:
    if shutil.which("shellcheck") is None:
        return ["shellcheck: not installed (bash scripts/setup.sh)"]
    files = sorted(str(p.relative_to(ctx.root)) for p in (ctx.root / "scripts").glob("*.sh"))
    files.append(".ci/run")
    # -x: follow `source scripts/lib.sh` (run from the checkout, as the directives say).
    rc, out = ctx.run(["shellcheck", "-x", "-f", "gcc", *files], capture=True)
    n = sum(1 for line in out.splitlines() if re.search(r":\d+:\d+: \w+: ", line))
    log(f"lint: shellcheck: {len(files)} file(s), {n} finding(s)")
    return [f"shellcheck: {n or f'exit code {rc}'}"] if rc != 0 else []


def _clang_tidy(ctx: Context) -> list[str]:
    tidy = shutil.which("run-clang-tidy")
    if tidy is None:
        return ["clang-tidy: run-clang-tidy not installed (bash scripts/setup.sh)"]
    database = ctx.build / "compile_commands.json"
    if not database.is_file():
        return [f"clang-tidy: no {database} (the build stage writes it)"]
    own = re.escape(str(ctx.root)) + "/(native|bindings)/"
    cmd = [tidy, "-p", ctx.build, f"-j{ctx.jobs}", "-quiet", own]
    rc, out = ctx.run(cmd, capture=True)
    findings = {
        ANSI.sub("", line)
        for line in out.splitlines()
        if re.search(r":\d+:\d+: (error|warning): ", line)
    }
    log(f"lint: clang-tidy: {len(findings)} finding(s)")
    return [f"clang-tidy: {len(findings) or f'exit code {rc}'}"] if rc != 0 or findings else []


def lint(ctx: Context) -> Outcome:
    found = _format_and_ruff(ctx) + _shellcheck(ctx) + _clang_tidy(ctx)
    return failed("; ".join(found)) if found else passed()
