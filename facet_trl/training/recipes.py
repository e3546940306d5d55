"""Recipes: YAML files of :class:`~facet_trl.training.config.Recipe`, with inheritance and overrides.

A recipe may start with ``base: NAME`` to extend another recipe (nested mappings are
merged, everything else replaced). Command-line overrides are dotted ``key=value``
pairs whose values are read as YAML (``ppo.lr=1e-3``, ``model.actor.hidden=[128,128]``).
The merged mapping is validated against the typed schema: an unknown or mistyped key
is a :class:`~facet_trl.config.ConfigError` naming it.

Example:
    >>> recipe = load_recipe("quickstart", ["train.iterations=2"])   # doctest: +SKIP
"""

from __future__ import annotations

import copy
import os
import pathlib
import re
from typing import Any

import yaml

from facet_trl.config import ConfigError, from_dict
from facet_trl.training.config import Recipe

RECIPE_DIR = pathlib.Path(os.environ.get("FACET_TRL_RECIPES", pathlib.Path(__file__).resolve().parents[2] / "recipes"))


class _Loader(yaml.SafeLoader):
    """YAML 1.2 floats: ``1e-3`` is a number (PyYAML's YAML 1.1 reads it as a string)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?|\.[0-9_]+(?:[eE][-+]?[0-9]+)?"
               r"|[0-9][0-9_]*[eE][-+]?[0-9]+|\.inf|\.Inf|\.INF|\.nan|\.NaN|\.NAN)$"),
    list("-+0123456789."),
)


def parse_yaml(text: str) -> Any:
    return yaml.load(text, Loader=_Loader)


def available_recipes() -> list[str]:
    return sorted(p.stem for p in RECIPE_DIR.glob("*.yaml"))


def recipe_path(name: str | os.PathLike) -> pathlib.Path:
    """``name`` as a path if it is a file, else ``recipes/NAME.yaml``."""
    path = pathlib.Path(name)
    if path.is_file():
        return path
    path = RECIPE_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError(f"unknown recipe {str(name)!r} (known: {', '.join(available_recipes())}; or a YAML path)")
    return path


def merge(base: dict[str, Any], update: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in update.items():
        out[key] = merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def recipe_dict(name: str | os.PathLike, _seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The merged mapping of recipe ``name`` (its ``base`` chain resolved)."""
    path = recipe_path(name)
    if str(path) in _seen:
        raise ConfigError(f"recipe {path} extends itself through {' -> '.join(_seen)}")
    data = parse_yaml(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"recipe {path}: expected a mapping at the top level")
    base = data.pop("base", None)
    if base is None:
        return data
    return merge(recipe_dict(base, (*_seen, str(path))), data)


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """``data`` with each dotted ``key=value`` set (values read as YAML)."""
    data = copy.deepcopy(data)
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"override {item!r} is not key=value (e.g. train.iterations=10)")
        node = data
        parts = key.split(".")
        for i, part in enumerate(parts[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"override {item!r}: {'.'.join(parts[: i + 1])} is not a section")
            node = child
        node[parts[-1]] = parse_yaml(raw)
    return data


def load_recipe(name: str | os.PathLike, overrides: list[str] | None = None) -> Recipe:
    """The validated recipe ``name`` with ``overrides`` applied."""
    return from_dict(Recipe, apply_overrides(recipe_dict(name), overrides or []))
