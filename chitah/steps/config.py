"""Checks of the workflow's config that its JSON schema cannot make.

The schema (``workflow/schemas/config.schema.yaml``) checks every key's type and range
when Snakemake parses the workflow; :func:`check_config` adds what it cannot see: keys
given twice in one YAML file (YAML keeps the last silently, so a release defined twice
loses the first), pairs of keys that must be ordered (``mag_min < mag_max``), a release
whose blue and red bands are one band, a release compared with itself, the demo's
options together.  ``workflow/rules/common.smk`` calls it at parse time, before any job.
"""

from __future__ import annotations

import os

import yaml

__all__ = ["ODD", "ORDERED", "ConfigError", "check_config", "find_duplicate_keys"]

#: (section, smaller, larger): the smaller key must be below the larger one.
ORDERED = (("preselect", "mag_min", "mag_max"), ("preselect", "colour_min", "colour_max"))
#: (section, key) of the sizes that must be odd (the object or the PSF on the centre pixel).
ODD = (("psf", "size"), ("cutouts", "size"))


class ConfigError(ValueError):
    """A workflow config that cannot be run (the message names the keys)."""


class _DuplicateKeyLoader(yaml.SafeLoader):
    """A safe YAML loader that records every key given twice in one mapping."""

    def __init__(self, stream):
        super().__init__(stream)
        self.duplicates = []

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                continue  # the constructor names unhashable keys itself
            if key in seen:
                self.duplicates.append((key, seen[key], key_node.start_mark.line + 1,
                                        node.start_mark.line + 1))
            else:
                seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


def find_duplicate_keys(path):
    """``[(key, first_line, second_line, mapping_line)]`` of the keys one YAML file gives
    twice in one mapping (1-based lines).

    Parameters
    ----------
    path : path-like
        A YAML file.
    """
    with open(path) as fh:
        loader = _DuplicateKeyLoader(fh)
        try:
            loader.get_single_data()
        finally:
            loader.dispose()
    return loader.duplicates


def _duplicates_message(path, duplicates, releases_line):
    out = []
    for key, first, second, mapping_line in duplicates:
        what = f"release {key!r}" if mapping_line == releases_line else f"key {key!r}"
        out.append(f"{path}: {what} is given twice (lines {first} and {second}); YAML keeps "
                   f"the last silently, so give each once")
    return out


def _releases_line(path):
    """1-based line of the ``releases:`` mapping's first key in a config file, or None."""
    with open(path) as fh:
        node = yaml.compose(fh, Loader=yaml.SafeLoader)
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            if k.value == "releases" and isinstance(v, yaml.MappingNode):
                return v.start_mark.line + 1
    return None


def check_config(config, configfiles=()):
    """Raise :class:`ConfigError` listing every problem of a workflow config the schema
    does not catch, each naming its key(s) (and file and lines for keys given twice).

    Parameters
    ----------
    config : dict
        The config as Snakemake merged it (schema defaults filled in).
    configfiles : list of path
        The YAML files it was read from (re-read to find keys given twice).
    """
    problems = []
    for path in dict.fromkeys(os.path.realpath(p) for p in configfiles):
        try:
            dup = find_duplicate_keys(path)
        except (OSError, yaml.YAMLError) as exc:
            problems.append(f"{path}: cannot re-read ({exc})")
            continue
        if dup:
            problems += _duplicates_message(path, dup, _releases_line(path))
    for section, lo, hi in ORDERED:
        block = config.get(section) or {}
        if lo in block and hi in block and not block[lo] < block[hi]:
            problems.append(f"{section}: {lo} ({block[lo]}) must be below {hi} ({block[hi]})")
    for section, key in ODD:
        value = (config.get(section) or {}).get(key)
        if isinstance(value, int) and value % 2 == 0:
            problems.append(f"{section}: {key} must be odd (centred on a pixel), got {value}")
    releases = config.get("releases") or {}
    for name, rel in releases.items():
        bands = (rel or {}).get("bands") or {}
        blue, red = bands.get("blue", "g"), bands.get("red", "z")
        if blue == red:
            problems.append(f"releases: {name}: bands: blue and red are both {blue!r}; the "
                            f"method needs two bands")
    for pair in config.get("compare") or []:
        a, b = pair
        for n in (a, b):
            if n not in releases:
                problems.append(f"compare: [{a}, {b}]: unknown release {n!r} (releases: "
                                f"{', '.join(releases)})")
        if a == b:
            problems.append(f"compare: [{a}, {b}]: a release compared with itself")
    if any((rel or {}).get("simulate") for rel in releases.values()):
        from ..bounds import from_mapping
        from ..sim.demo import DemoConfig

        try:
            from_mapping(DemoConfig, dict(config.get("demo") or {}), "demo")
        except ValueError as exc:
            problems.append(f"demo: {exc}")
    if problems:
        raise ConfigError("; ".join(problems) if len(problems) == 1 else
                          "\n  " + "\n  ".join(problems))
