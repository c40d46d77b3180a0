"""Every error a user can trigger is an STLError (stlreward/errors.py, docs/errors.md)."""

from __future__ import annotations

import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "stlreward"
BARE = re.compile(r"raise (ValueError|TypeError|RuntimeError|KeyError|FileNotFoundError)\b")
# Raised and caught on the next lines, never reaching a caller.
CAUGHT_AT_ONCE = {("envs/_checks.py", "raise TypeError")}


def test_no_module_raises_a_bare_builtin_error():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        where = path.relative_to(PACKAGE).as_posix()
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            match = BARE.search(line)
            if match and (where, match.group(0)) not in CAUGHT_AT_ONCE:
                found.append(f"{where}:{number}: {line.strip()}")
    assert not found, "raise an STLError subclass instead:\n" + "\n".join(found)
