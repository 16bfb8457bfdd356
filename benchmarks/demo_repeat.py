"""The twin demo run N times in a row: passes, failures and why.

``.venv/bin/python benchmarks/demo_repeat.py [N] [--cmd "..."] [--out DIR]``: runs
``make demo`` (the README's first command; or ``--cmd``) N times (default 1), one after
the other, keeps each run's output in ``DIR/run_NN.log`` (default ``out/demo_repeat``),
and prints one line per run (exit code, wall time, the failure reason the demo printed)
and the count. Asserts nothing; exit 0 when every run passed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def failure_reason(text: str, code: int) -> str:
    """What a failed run said about itself: the demo's FAILED line, else the last line."""
    found = re.findall(r"twin demo: FAILED: (.*)", text)
    if found:
        return found[-1].strip()
    lines = [line for line in text.splitlines() if line.strip()]
    return f"exit code {code}: {lines[-1].strip() if lines else 'no output'}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("n", nargs="?", type=int, default=1, help="runs (default 1)")
    ap.add_argument("--cmd", default="make demo", help="command of one run (default: make demo)")
    ap.add_argument("--out", type=Path, default=REPO / "out" / "demo_repeat",
                    help="directory of the runs' logs")
    a = ap.parse_args(argv)
    if a.n < 1:
        ap.error("N: need at least one run")
    a.out.mkdir(parents=True, exist_ok=True)
    cmd = shlex.split(a.cmd)
    print(f"demo repeat: {a.n} x `{a.cmd}` in {REPO}; logs in {a.out}/", flush=True)
    reasons: Counter[str] = Counter()
    passed = 0
    t_all = time.monotonic()
    for i in range(1, a.n + 1):
        t0 = time.monotonic()
        log = a.out / f"run_{i:02d}.log"
        with log.open("w") as f:
            code = subprocess.run(cmd, cwd=REPO, stdout=f, stderr=subprocess.STDOUT).returncode
        text = log.read_text(errors="replace")
        wall = time.monotonic() - t0
        ok = code == 0 and "twin demo: OK" in text
        if ok:
            passed += 1
            print(f"  run {i:2d}: PASS  ({wall:.0f} s)", flush=True)
        else:
            reason = failure_reason(text, code)
            reasons[reason] += 1
            print(f"  run {i:2d}: FAIL  ({wall:.0f} s, exit {code}): {reason}", flush=True)
    print(f"demo repeat: {passed}/{a.n} passed, {a.n - passed} failed "
          f"({time.monotonic() - t_all:.0f} s)")
    for reason, count in reasons.most_common():
        print(f"  {count} x {reason}")
    return 0 if passed == a.n else 1


if __name__ == "__main__":
    sys.exit(main())
