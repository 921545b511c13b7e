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

from saropt.area_products import check_product_files, resolve_products
from saropt.config_checks import check_config, check_product_paths, check_sar_product, check_utm_zone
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
        with path.open() as stream:  # the parser's messages then name the file
            data = yaml.safe_load(stream)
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


def coerce_overrides(overrides: dict[str, Any], schema: dict[str, Any]) -> dict[str, Any]:
    """Command-line overrides with their strings turned into the schema's types.

    Snakemake parses ``--config 'matching={levels: 2}'`` with YAML's base loader, so a nested
    value arrives as the string ``'2'`` (``'false'``, ``'0.5'``): each string whose schema
    type is not a string is read as YAML; the result is validated like any other value.
    """
    def types(node) -> set:
        t = node.get("type", [])
        return set([t] if isinstance(t, str) else t)

    def coerce(value, node):
        if not isinstance(node, dict):
            return value
        if isinstance(value, str) and "string" not in types(node):
            try:
                return yaml.safe_load(value)
            except yaml.YAMLError:
                return value
        if isinstance(value, dict):
            props = node.get("properties", {})
            return {k: coerce(v, props.get(k)) for k, v in value.items()}
        if isinstance(value, list):
            items = node.get("items")
            if isinstance(items, list):
                return [coerce(v, items[i] if i < len(items) else None) for i, v in enumerate(value)]
            return [coerce(v, items) for v in value]
        return value

    return coerce(dict(overrides), schema)


def _holds(data: dict[str, Any], field: str) -> bool:
    """Whether the nested mapping sets the key path ``a.b.c`` (or a parent of it)."""
    node: Any = data
    for part in field.split("."):
        if not isinstance(node, dict) or part not in node:
            return isinstance(node, (list, str, int, float, bool)) and node is not data
        node = node[part]
    return True


def validate_config(
    config: dict[str, Any], schema_path: str | os.PathLike, *, source: str = "config/config.yaml",
    overrides: dict[str, Any] | None = None, override_files=(),
) -> dict[str, Any]:
    """Validate the workflow configuration (after command-line overrides), then check that
    its keys agree with each other (:func:`saropt.config_checks.check_config`).

    overrides : the ``--config`` values (Snakemake's ``workflow.config_settings.config``):
        their strings are coerced to the schema's types, and an error in a key they set is
        blamed on the command line.
    override_files : the ``--configfile`` files: an error in a key one of them sets is
        blamed on that file (the last that sets it), else on ``source``.
    """
    config = copy.deepcopy(dict(config))
    if overrides:
        _merge(config, coerce_overrides(overrides, load_yaml(schema_path)))

    def blame(field: str | None):
        if field and overrides and _holds(overrides, field):
            return "the command line (--config)"
        for f in reversed([Path(p) for p in override_files]):
            if field and f.is_file() and _holds(load_yaml(f), field):
                return f
        return source

    try:
        out = validate(config, schema_path, source=source)
        check_config(out, source=source)
    except ConfigError as exc:
        where = blame(exc.field)
        if str(where) == str(exc.path):
            raise
        raise ConfigError(exc.reason, path=where, field=exc.field) from None
    return out


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> None:
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = value


def load_area(path: str | os.PathLike, schema_path: str | os.PathLike) -> dict[str, Any]:
    """Read and validate one study-area file; its name is the file stem.

    A real area's product paths are checked to exist, relative to the working directory,
    and its optional products and DEM to read (:mod:`saropt.area_products`; ``products.dem``
    becomes ``products.srtm``).
    """
    path = Path(path)
    data = load_yaml(path)
    if isinstance(data, dict) and data.get("kind", "synthetic") != "real" and "products" in data:
        raise ConfigError(f"products: only for kind: real (this area is kind: "
                          f"{data.get('kind', 'synthetic')}, whose products are generated); "
                          "set kind: real to read your products, or remove products",
                          path=path, field="products")
    area = validate(data, schema_path, source=path) if Path(schema_path).is_file() else data
    area.setdefault("name", path.stem)
    check_utm_zone(area, source=path)
    resolve_products(area, source=path)
    check_product_paths(area, source=path)
    check_sar_product(area, source=path)
    check_product_files(area, source=path)
    return area


def write_resolved_config(config: dict[str, Any], path: str | os.PathLike) -> None:
    """Write the validated config (defaults filled) beside the results, for provenance."""
    from saropt.io.atomic import write_text

    check_results_folder(Path(path).parent)
    write_text(path, yaml.safe_dump(dict(config), sort_keys=False))


def check_results_folder(folder: str | os.PathLike) -> None:
    """Refuse a results folder that cannot hold the run: a link to nothing, or a file."""
    folder = Path(folder)
    if folder.is_symlink() and not folder.exists():
        raise ConfigError(f"{folder} is a link to {os.readlink(folder)}, which does not exist; "
                          "expected a folder for the results (create the target, or remove the "
                          "link)", path=folder)
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"{folder} is a file; expected a folder for the results (move the "
                          "file away)", path=folder)
