"""`python -m services.renderer --port N`: serve the renderer (settings from PIGI_RENDERER_*)."""

from __future__ import annotations

import argparse

from services.renderer.api import serve
from services.renderer.settings import Settings


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m services.renderer", description=__doc__)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8003)
    args = parser.parse_args(argv)
    serve(Settings(), host=args.host, port=args.port)


if __name__ == "__main__":
    main()
