"""Where a rule's log goes: its ``log:`` file, one format for every rule."""

from __future__ import annotations

import logging


def setup_logging(path) -> None:
    logging.basicConfig(filename=str(path), level=logging.INFO, force=True,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")


def run_rule(main, snakemake) -> None:
    """Run a rule script's ``main(snakemake)`` with its log set up, and write any exception,
    with its traceback, to the rule's ``log:`` file before it propagates: the log
    Snakemake points to (on Slurm the only place a user looks) holds the error."""
    from saropt.io.rule_profile import profiled

    if snakemake.log:
        setup_logging(snakemake.log[0])
    name = getattr(snakemake, "rule", None) or "rule"
    try:
        items = getattr(getattr(snakemake, "wildcards", None), "items", None)
        with profiled(name, dict(items()) if callable(items) else {}):
            main(snakemake)
    except BaseException:
        logging.getLogger("saropt.rule").exception("%s failed", name)
        logging.shutdown()
        raise
