"""Where a rule's log goes: its ``log:`` file, one format for every rule."""

from __future__ import annotations

import logging


def setup_logging(path) -> None:
    logging.basicConfig(filename=str(path), level=logging.INFO, force=True,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
