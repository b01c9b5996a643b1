#!/usr/bin/env python3
"""The declared rust-version must be at least every locked dependency's own rust-version.

Only one toolchain can be installed on the project's machines, so the MSRV cannot be proven by
building with it; this check catches the common way it silently becomes false (a lock-file update
that pulls in a crate needing a newer compiler)."""
import json
import subprocess
import sys

meta = json.loads(subprocess.check_output(["cargo", "metadata", "--format-version", "1", "--locked"]))
ws = set(meta["workspace_members"])
ver = lambda s: tuple(int(x) for x in s.split("."))
declared = {p["rust_version"] for p in meta["packages"] if p["id"] in ws}
assert len(declared) == 1 and None not in declared, f"workspace members declare {declared}"
declared = declared.pop()
need = max((ver(p["rust_version"]), p["name"], p["version"]) for p in meta["packages"] if p.get("rust_version") and p["id"] not in ws)
if ver(declared) < need[0]:
    sys.exit(f"rust-version {declared} is below what {need[1]} {need[2]} needs ({'.'.join(map(str, need[0]))})")
print(f"rust-version {declared} covers every locked dependency (highest: {need[1]} {need[2]} needs {'.'.join(map(str, need[0]))})")
