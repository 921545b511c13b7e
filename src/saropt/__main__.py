"""``python -m saropt``: the command line (:mod:`saropt.cli`)."""

from saropt.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
