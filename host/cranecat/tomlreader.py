"""Typed, strict access to a parsed TOML document (controller config, plant parameters)."""
from __future__ import annotations

import math


class TomlReader:
    """Typed access to a parsed TOML document; errors name the file and the key."""

    def __init__(self, data: dict, source: str, error: type[ValueError] = ValueError):
        self.data = data
        self.source = source
        self.error = error
        self.used: set[str] = set()

    def mark(self, dotted: str) -> None:
        """Record a key read directly from `data` (so check_all_used accepts it)."""
        self.used.add(dotted)

    def check_all_used(self) -> None:
        """Reject keys nobody read: a typo in a gain must not silently fall back to nothing."""
        unknown = sorted(k for k in _leaf_keys(self.data) if k not in self.used)
        if unknown:
            raise self.error(f"{self.source}: unknown key{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}")

    def flag(self, section: str, key: str) -> bool:
        value = self._get(section, key)
        if not isinstance(value, bool):
            raise self.error(f"{self.source}: {section}.{key} must be true or false, got {value!r}")
        return value

    def _get(self, section: str, key: str):
        node = self.data
        for part in section.split("."):
            if not isinstance(node, dict) or part not in node:
                raise self.error(f"{self.source}: missing section [{section}]")
            node = node[part]
        if key not in node:
            raise self.error(f"{self.source}: missing key {section}.{key}")
        self.used.add(f"{section}.{key}")
        return node[key]

    def number(self, section: str, key: str, lo: float, hi: float) -> float:
        value = self._get(section, key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(f"{self.source}: {section}.{key} must be a number, got {value!r}")
        if not lo <= value <= hi:
            raise self.error(f"{self.source}: {section}.{key} = {value} outside [{lo}, {hi}]")
        return float(value)

    def choice(self, section: str, key: str, allowed: tuple[int, ...]) -> int:
        value = self._get(section, key)
        if isinstance(value, bool) or value not in allowed:
            raise self.error(f"{self.source}: {section}.{key} must be one of {allowed}, got {value!r}")
        return int(value)

    def vector(self, section: str, key: str, length: int) -> list[float]:
        value = self._get(section, key)
        if (not isinstance(value, list) or len(value) != length
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            raise self.error(f"{self.source}: {section}.{key} must be a list of {length} numbers")
        return [float(v) for v in value]

    def pair(self, section: str, key: str) -> tuple[float, float]:
        lo, hi = self.vector(section, key, 2)
        if lo >= hi:
            raise self.error(f"{self.source}: {section}.{key} needs min < max, got [{lo}, {hi}]")
        return lo, hi


def _leaf_keys(data: dict, prefix: str = ""):
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _leaf_keys(value, dotted + ".")
        else:
            yield dotted
