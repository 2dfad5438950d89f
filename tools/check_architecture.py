#!/usr/bin/env python3
"""Checks that docs/architecture.md's header table lists every header under include/gestalt/,
once, and nothing else (the table is how a contributor finds where a thing lives), and that each
level includes only the levels below it (docs/architecture.md: "a level includes only the levels
below it and core/")."""
import glob, os, re, sys

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
headers = sorted(os.path.relpath(p, os.path.join(root, "include/gestalt")) for p in glob.glob(os.path.join(root, "include/gestalt/**/*.hpp"), recursive=True))
text = open(os.path.join(root, "docs/architecture.md"), encoding="utf-8").read()
listed = re.findall(r"^\| `([^`]+\.hpp)` \|", text, re.M)
missing = [h for h in headers if h not in listed]
extra = [h for h in listed if h not in headers]
twice = sorted({h for h in listed if listed.count(h) > 1})
for what, items in (("not in docs/architecture.md", missing), ("listed but absent", extra), ("listed twice", twice)):
    for h in items:
        print(f"architecture table: {h}: {what}")
# What each folder may include besides itself.
below = {
    "core": set(), "io": {"core"}, "synth": {"core"}, "opencv": {"core", "signal", "io"}, "ros": {"core"}, "pcl": {"core"},
    "signal": {"core"}, "primitive": {"core", "signal"}, "structural": {"core", "signal", "primitive"},
    "learn": {"core"}, "partition": {"core"}, "grouping2d": {"core", "signal"},
    "assembly": {"core", "signal", "structural", "learn", "grouping2d"},
    "pipeline": {"core", "signal", "primitive", "structural", "learn", "partition", "assembly"},
    "eval": {"core", "signal", "primitive", "structural", "learn", "partition", "pipeline", "grouping2d", "assembly"},
}
layering = []
for h in headers:
    level = h.split("/")[0]
    for inc in re.findall(r'^#include "gestalt/([a-z0-9_]+)/', open(os.path.join(root, "include/gestalt", h), encoding="utf-8").read(), re.M):
        if inc != level and inc not in below.get(level, set()):
            layering.append(f"layering: {h} includes gestalt/{inc}/ (a {level}/ header may include {sorted(below.get(level, set()))})")
print("\n".join(layering)) if layering else None
if missing or extra or twice or layering:
    sys.exit(1)
print(f"architecture table: {len(headers)} headers, each listed once; every level includes only those below it")
