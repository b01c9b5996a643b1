#!/usr/bin/env python3
"""Crude Rust function-length report: lines from `fn` to its matching brace, outside #[cfg(test)] modules."""
import re, sys, pathlib
limit = int(sys.argv[1]) if len(sys.argv) > 1 else 150
roots = sys.argv[2:] or ["crates", "src"]
for root in roots:
    for p in sorted(pathlib.Path(root).rglob("*.rs")):
        if "/tests/" in str(p) or "/benches/" in str(p) or "/examples/" in str(p):
            continue
        lines = p.read_text().splitlines()
        test_start = None
        for i, l in enumerate(lines):
            if l.strip().startswith("#[cfg(test)]"):
                test_start = i; break
        i = 0
        n = len(lines) if test_start is None else test_start
        while i < n:
            m = re.match(r"\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?fn\s+(\w+)", lines[i])
            if m:
                depth = 0; started = False; j = i
                while j < len(lines):
                    s = re.sub(r'"([^"\\]|\\.)*"', '""', lines[j]); s = re.sub(r"//.*", "", s)
                    s = re.sub(r"'([^'\\]|\\.)'", "''", s)
                    for ch in s:
                        if ch == "{": depth += 1; started = True
                        elif ch == "}": depth -= 1
                    if started and depth == 0: break
                    if not started and s.rstrip().endswith(";"): break
                    j += 1
                ln = j - i + 1
                if ln > limit:
                    print(f"{ln:5d} {p}:{i+1} {m.group(6)}")
            i += 1
