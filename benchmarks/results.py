"""Where the benchmarks write what they measured: one section per benchmark in
`benchmarks/RESULTS.md`, replaced on every run, stamped with the commit and the machine, so
that no figure is ever copied by hand.

    from benchmarks.results import write_section
    write_section("bench_clearance", "what was run", table_lines)

or, for a benchmark that prints its figures, everything it prints:

    with recorded("bench_fk"):
        main()
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import io
import os
import platform
import re
import subprocess
import sys

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "RESULTS.md")
_HEADER = ("# Benchmark results\n\nWritten by the benchmark scripts (`benchmarks/results.py`); each section is "
           "replaced by its script's last run. Ratios compare runs made side by side in that one run.\n")


def commit() -> str:
    """The checked-out commit (with '+changes' when the tree differs from it)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True).stdout.strip()
        return rev + ("+changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def machine() -> str:
    """CPU model, core count and Python, and how fast a plain Python loop runs right now
    (this machine's speed varies from day to day)."""
    import time

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            m = re.search(r"model name\s*:\s*(.+)", f.read())
            cpu = m.group(1).strip() if m else cpu
    except OSError:
        pass
    t = time.perf_counter()
    x = 0
    for i in range(10_000_000):
        x += i
    loop = time.perf_counter() - t
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}; a loop of 10^7 additions {loop:.2f} s"


_COMMIT = commit()
"""The commit the benchmark started from (taken when it imports this module)."""


def write_section(name: str, how: str, lines: list[str], path: str = RESULTS) -> str:
    """Replace (or add) the section `name` of RESULTS.md (or `path`) with `how` (the command
    run) and `lines` (markdown). Returns the section's text."""
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    body = (f"## {name}\n\n`{how}`, commit {_COMMIT}, {stamp}; {machine()}.\n\n" + "\n".join(lines).rstrip()
            + "\n")
    text = open(path).read() if os.path.isfile(path) else _HEADER
    pattern = re.compile(rf"^## {re.escape(name)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(lambda _m: body + "\n", text)
    else:
        text = text.rstrip() + "\n\n" + body
    with open(path, "w") as f:
        f.write(text.rstrip() + "\n")
    return body


class _Tee(io.TextIOBase):
    def __init__(self, *streams):
        self.streams = streams

    def write(self, s: str) -> int:
        for st in self.streams:
            st.write(s)
        return len(s)

    def flush(self) -> None:
        for st in self.streams:
            st.flush()


@contextlib.contextmanager
def recorded(name: str, path: str = RESULTS):
    """Print as usual, and write what was printed into section `name` of RESULTS.md (or
    `path`) as the command that ran it, when the block ends without an error."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(_Tee(sys.stdout, buf)):
        yield
    how = " ".join(["python -m benchmarks." + name] + sys.argv[1:])
    write_section(name, how, ["```"] + buf.getvalue().rstrip().splitlines() + ["```"], path=path)
