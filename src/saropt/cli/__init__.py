"""The ``saropt`` command line: one subcommand per stage over the library entry points
that the workflow's rules call, for users who do not run Snakemake.

``saropt SUBCOMMAND --help`` lists each one's inputs and options. Progress is logged to
stderr, the stage's summary is printed as JSON on stdout, and a saropt error (bad input,
bad config value, a file that cannot be written) prints its message and exits with status 2,
without a traceback unless ``--debug``.
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
from types import ModuleType

from saropt.cli import adjust, evaluate, fit_sar_rpc, match, reconstruct
from saropt.errors import SaroptError

#: the subcommands, in the pipeline's order; each module has NAME, HELP,
#: add_arguments(parser) and run(args)
SUBCOMMANDS: tuple[ModuleType, ...] = (fit_sar_rpc, adjust, match, reconstruct, evaluate)
#: exit status of a saropt error (bad input or config, as argparse's usage errors)
EXIT_ERROR = 2
#: exit status after Ctrl-C
EXIT_INTERRUPTED = 130
#: log line format on stderr
LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def plain(text: str | None) -> str:
    """A docstring without its reStructuredText roles and literals, for ``--help``."""
    text = re.sub(r":\w+:`~?([^`]+)`", r"\1", text or "")
    return text.replace("``", "")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with one subparser per entry of :data:`SUBCOMMANDS`."""
    from saropt import __version__

    parser = argparse.ArgumentParser(
        prog="saropt",
        description="SAR-optical stereogrammetry (Bagheri et al. 2018), stage by stage: "
                    "fit-sar-rpc -> adjust -> match -> reconstruct -> evaluate. Parameters "
                    "default to the workflow's (config/config.yaml); --config and --set "
                    "change them.",
        epilog="Errors exit with status 2 and one line on stderr (--debug: a traceback).")
    parser.add_argument("--version", action="version", version=f"saropt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="SUBCOMMAND", required=True)
    for module in SUBCOMMANDS:
        p = sub.add_parser(module.NAME, help=module.HELP, description=plain(module.__doc__))
        module.add_arguments(p)
        p.set_defaults(run=module.run)
    return parser


class StderrHandler(logging.StreamHandler):
    """A stream handler that writes to whatever ``sys.stderr`` is at each record (so a
    caller that swaps stderr, e.g. a test capturing it, gets the lines)."""

    @property  # type: ignore[override]
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:
        pass


def setup_logging(*, quiet: bool, debug: bool) -> None:
    """Progress on stderr: INFO (default), WARNING (``--quiet``) or DEBUG (``--debug``)."""
    level = logging.DEBUG if debug else logging.WARNING if quiet else logging.INFO
    logging.basicConfig(handlers=[StderrHandler()], level=level, format=LOG_FORMAT, force=True)
    for noisy in ("numba", "matplotlib", "rasterio", "PIL", "fiona"):
        logging.getLogger(noisy).setLevel(max(level, logging.INFO))


def main(argv: list[str] | None = None) -> int:
    """Run one subcommand; returns the exit status (0, or :data:`EXIT_ERROR`)."""
    args = build_parser().parse_args(argv)
    setup_logging(quiet=args.quiet, debug=args.debug)
    try:
        args.run(args)
    except SaroptError as exc:
        if args.debug:
            raise
        print(f"saropt {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"saropt {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0
