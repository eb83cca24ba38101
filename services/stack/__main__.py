"""`python -m services.stack SERVICE ...`: run one service of the stack in the foreground
(the entry point the local stack and docker-compose.yml both use), or `up`/`down`/
`status`/`demo` the local stack. Same options as the `pigi` commands of services.stack.cli.
"""

from __future__ import annotations

import argparse
import sys

from services.cli.arguments import CliError
from services.stack.cli import add_commands, add_service_commands
from services.stack.stack import StackError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.stack", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    add_service_commands(sub)
    add_commands(sub)
    args = parser.parse_args(argv)
    try:
        args.run(args)
    except (CliError, StackError) as err:
        print(f"{parser.prog} {args.command}: error: {err}", file=sys.stderr)
        return 2
    except SystemExit as done:
        return done.code if isinstance(done.code, int) else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
