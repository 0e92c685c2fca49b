"""``python -m bench [NAME ...]``: run every ``bench/bench_*.py`` (or the named ones) in turn.

Each benchmark prints medians and ratios; none asserts a time (the machines are shared).
"""

from __future__ import annotations

import importlib
import pathlib
import sys


def main(argv: list[str] | None = None) -> int:
    names = list(sys.argv[1:] if argv is None else argv)
    here = pathlib.Path(__file__).resolve().parent
    available = sorted(p.stem for p in here.glob("bench_*.py"))
    selected = [n if n.startswith("bench_") else f"bench_{n}" for n in names] or available
    for name in selected:
        if name not in available:
            print(f"unknown benchmark {name!r}; available: {', '.join(available)}", file=sys.stderr)
            return 2
        print(f"== {name} ==", flush=True)
        importlib.import_module(f"bench.{name}").main()
        print(flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
