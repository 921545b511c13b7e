"""Configuration and study-area files: JSON-schema validation with defaults.

Validation fills every missing key with its schema default and stops on the first problem
with a :class:`~saropt.errors.ConfigError` that names the file, the key path and what was
expected (e.g. ``config/config.yaml: field 'matching.pathz': unknown key``).
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from saropt.errors import ConfigError


def _with_defaults(validator_class):
    validate_props = validator_class.VALIDATORS["properties"]

    def set_defaults(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for key, sub in properties.items():
                if isinstance(sub, dict) and "default" in sub and key not in instance:
                    instance[key] = copy.deepcopy(sub["default"])
        yield from validate_props(validator, properties, instance, schema)

    return jsonschema.validators.extend(validator_class, {"properties": set_defaults})


_DefaultingValidator = _with_defaults(jsonschema.Draft7Validator)


def _key_path(error: jsonschema.ValidationError) -> str:
    return ".".join(str(p) for p in error.absolute_path) or "<root>"


def _describe(error: jsonschema.ValidationError) -> tuple[str, str]:
    path = _key_path(error)
    if error.validator == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        key = (path + "." if path != "<root>" else "") + ",".join(extra)
        return key, f"unknown key {extra}; expected one of {allowed}"
    expected = error.schema.get("description")
    msg = error.message
    if expected:
        msg += f" (expected: {expected})"
    return path, msg


def load_yaml(path: str | os.PathLike) -> dict[str, Any]:
    """Read a YAML mapping, with errors naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("file not found", path=path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"not valid YAML: {exc}", path=path) from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"expected a mapping at the top level, got {type(data).__name__}", path=path)
    return data


def validate(
    data: dict[str, Any], schema_path: str | os.PathLike, *, source: str | os.PathLike | None = None
) -> dict[str, Any]:
    """Validate ``data`` against the YAML schema, returning a copy with defaults filled in.

    Raises
    ------
    ConfigError naming ``source`` (the file the data came from), the key path and the problem.
    """
    schema = load_yaml(schema_path)
    out = copy.deepcopy(dict(data))
    validator = _DefaultingValidator(schema)
    errors = sorted(validator.iter_errors(out), key=lambda e: (len(e.absolute_path), e.message))
    if errors:
        field, msg = _describe(errors[0])
        more = f" (and {len(errors) - 1} more problem(s))" if len(errors) > 1 else ""
        raise ConfigError(msg + more, path=source or "config", field=field)
    return out


def validate_config(
    config: dict[str, Any], schema_path: str | os.PathLike, *, source: str = "config/config.yaml"
) -> dict[str, Any]:
    """Validate the workflow configuration (after command-line overrides)."""
    return validate(config, schema_path, source=source)


def load_area(path: str | os.PathLike, schema_path: str | os.PathLike) -> dict[str, Any]:
    """Read and validate one study-area file; its name is the file stem.

    A real area's product paths are checked to exist, relative to the working directory.
    """
    path = Path(path)
    data = load_yaml(path)
    area = validate(data, schema_path, source=path) if Path(schema_path).is_file() else data
    area.setdefault("name", path.stem)
    for key, product in (area.get("products") or {}).items():
        if product is not None and not Path(product).exists():
            raise ConfigError(f"product file not found: {product}", path=path, field=f"products.{key}")
    return area


def write_resolved_config(config: dict[str, Any], path: str | os.PathLike) -> None:
    """Write the validated config (defaults filled) beside the results, for provenance."""
    from saropt.io.atomic import write_text

    write_text(path, yaml.safe_dump(dict(config), sort_keys=False))
