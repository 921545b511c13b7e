"""What every subcommand shares: the common options, the stage's config (the workflow
schema's defaults, a config file, ``--set`` overrides), the input checks and the output
folder.

The defaults come from the same schema the workflow validates its config against
(``workflow/schemas/config.schema.yaml``, shipped in the package as
``saropt/data/schemas/config.schema.yaml``), so a subcommand and the rule it stands for
run with the same parameters.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from saropt.config import load_yaml, validate
from saropt.errors import ConfigError, InputError, OutputError

log = logging.getLogger(__name__)

#: the workflow's config schema inside the package
SCHEMA = resources.files("saropt") / "data" / "schemas" / "config.schema.yaml"
#: blamed in errors about ``--set`` values
SET_SOURCE = "the command line (--set)"


def schema_path() -> Path:
    """The packaged config schema, a plain file (setuptools installs packages unzipped)."""
    return Path(str(SCHEMA))


def section_schema(section: str) -> dict[str, Any]:
    """The schema of one config section (``sar_rpc``, ``matching``, ...)."""
    return load_yaml(schema_path())["properties"][section]


def cost_choices() -> list[str]:
    """The matching costs the workflow accepts (the schema's enum of ``matching.costs``)."""
    return list(section_schema("matching")["properties"]["costs"]["items"]["enum"])


def add_common_options(parser: argparse.ArgumentParser, section: str) -> None:
    """``-o``, ``--config``, ``--set``, ``--quiet``, ``--debug``; ``section`` names the
    config section whose keys ``--set`` takes."""
    keys = ", ".join(sorted(section_schema(section).get("properties", {})))
    parser.add_argument("-o", "--out-dir", required=True, type=Path, metavar="DIR",
                        help="folder of the outputs (created; files are written atomically)")
    parser.add_argument("--config", type=Path, metavar="YAML",
                        help=f"a config file like config/config.yaml; its {section!r} section "
                             "is used (default: the workflow's defaults)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        dest="overrides",
                        help=f"override one key of the {section!r} section (a YAML value; "
                             f"repeatable). Keys: {keys}")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="log warnings and errors only (default: progress on stderr)")
    parser.add_argument("--debug", action="store_true",
                        help="debug logging, and a traceback on errors")


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``["levels=2", "p2_adaptive=true"]`` -> ``{"levels": 2, "p2_adaptive": True}``."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"expected KEY=VALUE, got {item!r}", path=SET_SOURCE)
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise ConfigError(f"not a YAML value: {value!r} ({exc})", path=SET_SOURCE,
                              field=key.strip()) from None
    return out


def stage_config(args: argparse.Namespace, section: str) -> dict[str, Any]:
    """The validated ``section`` of the config: the schema's defaults, then ``--config``'s
    section, then ``--set``; an error names the file or the command line and the key."""
    data: dict[str, Any] = {}
    source: Any = SET_SOURCE
    if args.config is not None:
        data = load_yaml(args.config)
        source = args.config
    # the schema requires a study area; none is run here
    data.setdefault("areas", ["cli"])
    overrides = parse_overrides(args.overrides)
    if overrides:
        if not isinstance(data.get(section, {}), dict):
            raise ConfigError("expected a mapping", path=source, field=section)
        data[section] = dict(data.get(section) or {}, **overrides)
    try:
        out = validate(data, schema_path(), source=source)
    except ConfigError as exc:
        if overrides and exc.field and exc.field.split(".")[:2][-1] in overrides:
            raise ConfigError(exc.reason, path=SET_SOURCE, field=exc.field) from None
        raise
    return dict(out[section])


def add_input_files(parser: argparse.ArgumentParser, inputs) -> None:
    """One ``--name PATH`` option per ``(name, required, help)`` of a subcommand's inputs."""
    for name, required, text in inputs:
        parser.add_argument("--" + name.replace("_", "-"), dest=name, type=Path,
                            required=required, metavar="PATH", help=text)


def input_paths(args: argparse.Namespace, inputs) -> dict[str, Path | None]:
    """The parsed paths of those inputs, by name."""
    return {name: getattr(args, name) for name, _, _ in inputs}


def require_files(paths: dict[str, Path | None], positional: tuple[str, ...] = ()) -> None:
    """Stop with an :class:`InputError` naming the argument (``--sar-rpc``, or the
    positional's name) when a given input file is missing."""
    for name, path in paths.items():
        if path is not None and not Path(path).is_file():
            field = name if name in positional else "--" + name.replace("_", "-")
            raise InputError("file not found", path=path, field=field)


def output_paths(out_dir: Path, names: dict[str, str]) -> dict[str, str]:
    """``{key: out_dir/name}``, the folder created; :class:`OutputError` (exit status 2)
    when it cannot be: a file of that name, a read-only or missing parent."""
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError("is a file; expected an output folder (-o)", path=out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the output folder (-o): {exc.strerror}",
                          path=out_dir) from None
    return {key: str(out_dir / name) for key, name in names.items()}


def report(summary: Any, outputs: dict[str, str]) -> None:
    """Log the files written and print the stage's summary as JSON on stdout."""
    for key, path in outputs.items():
        if Path(path).exists():
            log.info("wrote %s (%s)", path, key)
    json.dump(summary, sys.stdout, indent=2, sort_keys=True, default=str)
    sys.stdout.write("\n")
