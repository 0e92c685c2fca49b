"""``python -m service``: run the HTTP service with uvicorn (what ``make run`` calls)."""

from __future__ import annotations

import argparse

import uvicorn


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m service", description=__doc__)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8000)
    args = parser.parse_args(argv)
    uvicorn.run("service.main:app", host=args.host, port=args.port, log_config=None)


if __name__ == "__main__":
    main()
