"""YAML loading that remembers where every value came from.

PyYAML's plain loader forgets line numbers; the generator must report `file:line` for
bad input, so mappings and sequences are built as `YMap` / `YSeq`, which carry the line
of the node and of each key / item. Duplicate keys are an error (PyYAML would silently
keep the last one).
"""
from __future__ import annotations

from cranecat.errors import InputError
from pathlib import Path
from typing import Any

import yaml


class SpecError(InputError):
    """Bad generator input; str() is `file:line: message`."""

    def __init__(self, message: str, file: str | Path | None = None, line: int | None = None):
        self.message = message
        self.file = str(file) if file is not None else None
        self.line = line
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = self.file or "<input>"
        if self.line is not None:
            where += f":{self.line}"
        return f"{where}: {self.message}"


class YMap(dict):
    """dict with `line` (1-based) of the mapping and `key_lines[key]`."""

    line: int = 0
    key_lines: dict

    def line_of(self, key: str) -> int:
        return self.key_lines.get(key, self.line)


class YSeq(list):
    """list with `line` of the sequence and `item_lines[i]`."""

    line: int = 0
    item_lines: list

    def line_of(self, index: int) -> int:
        return self.item_lines[index] if index < len(self.item_lines) else self.line


class _LineLoader(yaml.SafeLoader):
    def construct_yaml_map(self, node):  # noqa: D401 - PyYAML hook
        data = YMap()
        data.line = node.start_mark.line + 1
        data.key_lines = {}
        yield data
        for key_node, value_node in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                raise SpecError("mapping key must be a scalar", self.name, key_node.start_mark.line + 1) from None
            if key in data:
                raise SpecError(f"duplicate key {key!r}", self.name, key_node.start_mark.line + 1)
            data[key] = self.construct_object(value_node, deep=True)
            data.key_lines[key] = key_node.start_mark.line + 1

    def construct_yaml_seq(self, node):
        data = YSeq()
        data.line = node.start_mark.line + 1
        data.item_lines = [item.start_mark.line + 1 for item in node.value]
        yield data
        data.extend(self.construct_object(item, deep=True) for item in node.value)


_LineLoader.add_constructor("tag:yaml.org,2002:map", _LineLoader.construct_yaml_map)
_LineLoader.add_constructor("tag:yaml.org,2002:seq", _LineLoader.construct_yaml_seq)


def load_yaml(path: str | Path) -> Any:
    """Parse `path`; syntax errors and unreadable files become SpecError."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"cannot read: {exc}", path) from None
    loader = _LineLoader(text)
    loader.name = str(path)
    try:
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        raise SpecError(f"YAML syntax: {exc.problem or exc.context}", path, line) from None
    except yaml.YAMLError as exc:
        raise SpecError(f"YAML: {exc}", path) from None
    finally:
        loader.dispose()
