#!/usr/bin/env python3
"""Replaces the section NAME of a markdown FILE with standard input.

    splice.py FILE NAME < section.md

The section lies between `<!-- NAME:begin -->` and `<!-- NAME:end -->`; when the file has no
such section it is appended. The file is written to a temporary file and renamed into place.
Used by scripts/compare-python.sh, scripts/compare-real.sh and scripts/scaling.sh, which
write their parts of docs/performance.md.
"""
import os, sys, tempfile

path, name = sys.argv[1], sys.argv[2]
begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
section = f"{begin}\n{sys.stdin.read().rstrip()}\n{end}"
text = open(path).read() if os.path.exists(path) else ""
if begin in text and end in text:
    head, rest = text.split(begin, 1)
    tail = rest.split(end, 1)[1]
    text = head + section + tail
else:
    text = text.rstrip() + ("\n\n" if text else "") + section + "\n"
fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)), prefix=".splice-")
with os.fdopen(fd, "w") as f:
    f.write(text)
os.replace(tmp, path)
