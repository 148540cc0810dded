"""PDO record codecs built from the generated layout (cranecat.pdo.generated_layout).

Two independent implementations of one layout:
  * the construct path (`decode` / `encode`): a construct Struct; bit sub-fields are
    read with a peeked, byte-swapped BitStruct, so it shares no bit arithmetic with
  * the fast path (`decode_fast` / `encode_fast`): one precompiled struct.Struct and
    straight-line shift/mask code generated for the layout -- what the control loop uses.
Tests prove both equal. Records are plain dicts keyed by field name, in `names` order.
"""
from __future__ import annotations

from cranecat.errors import InputError
import struct
from typing import Any, Callable, Mapping

import construct as cs

# EtherCAT type -> construct field / struct format character (little-endian wire)
_CONSTRUCT = {
    "SINT": cs.Int8sl, "INT": cs.Int16sl, "DINT": cs.Int32sl, "LINT": cs.Int64sl,
    "USINT": cs.Int8ul, "UINT": cs.Int16ul, "UDINT": cs.Int32ul, "ULINT": cs.Int64ul,
    "REAL": cs.Float32l, "LREAL": cs.Float64l,
}
_STRUCT_CHAR = {"SINT": "b", "INT": "h", "DINT": "i", "LINT": "q", "USINT": "B", "UINT": "H",
                "UDINT": "I", "ULINT": "Q", "REAL": "f", "LREAL": "d"}
_FLOAT_TYPES = ("REAL", "LREAL")
#: Largest finite value per float type; anything else (NaN, inf, beyond) is refused on encode.
_FLOAT_MAX = {"REAL": struct.unpack("<f", b"\xff\xff\x7f\x7f")[0], "LREAL": 1.7976931348623157e308}


class PdoLengthError(InputError, ValueError):
    """Process data of the wrong length for a device/direction."""

    def __init__(self, device: str, direction: str, expected: int, got: int):
        self.device, self.direction, self.expected, self.got = device, direction, expected, got
        super().__init__(f"{device} {direction} PDO: expected {expected} bytes, got {got}")


class PdoValueError(InputError, ValueError):
    """A record value that does not fit its field (wrong type, out of range, NaN/inf)."""


class Codec:
    """Encoder/decoder of one PDO direction of one device."""

    def __init__(self, device: str, direction: str, pdo: Mapping[str, Any]):
        self.device, self.direction = device, direction
        self.fields = tuple(pdo["fields"])
        self.size = int(pdo["size"])
        self.words = tuple(f["name"] for f in self.fields)        # top-level entries, wire order
        # Bit sub-fields: (word name, word position, name, shift, mask, is_bool)
        self._bits = tuple(
            (f["name"], i, b["name"], b["shift"], (1 << b["width"]) - 1, b["width"] == 1)
            for i, f in enumerate(self.fields) for b in f.get("bits", ()))
        names: list[str] = []
        for f in self.fields:
            names.append(f["name"])
            names += [b["name"] for b in f.get("bits", ())]
        self.names = tuple(names)
        self._float = {f["name"] for f in self.fields if f["type"] in _FLOAT_TYPES}
        self._float_type = {f["name"]: f["type"] for f in self.fields if f["type"] in _FLOAT_TYPES}
        self._float_max = tuple((n, _FLOAT_MAX[t]) for n, t in self._float_type.items())
        self._struct = struct.Struct("<" + "".join(_STRUCT_CHAR[f["type"]] for f in self.fields))
        if self._struct.size != self.size:
            raise ValueError(f"{device} {direction}: layout size {self.size} != fields {self._struct.size}")
        self._construct = self._build_construct()
        self._compiled = None
        self._build_fast_paths()

    # ---- construct path ---------------------------------------------------------------
    def _build_construct(self) -> cs.Struct:
        members = []
        for f in self.fields:
            if f.get("bits"):
                members.append(f"_{f['name']}_bits" / cs.Peek(self._bit_struct(f)))
            members.append(f["name"] / _CONSTRUCT[f["type"]])
        return cs.Struct(*members)

    @staticmethod
    def _bit_struct(field: Mapping[str, Any]):
        """Word bits MSB first (ByteSwapped turns the LE word into BitStruct's order)."""
        width = {"USINT": 8, "UINT": 16, "UDINT": 32, "ULINT": 64}[field["type"]]
        pos, parts = width, []
        for b in sorted(field["bits"], key=lambda b: -b["shift"]):
            top = b["shift"] + b["width"]
            if top < pos:
                parts.append(cs.Padding(pos - top))
            item = cs.Flag if b["width"] == 1 else cs.BitsInteger(b["width"])
            parts.append(b["name"] / item)
            pos = b["shift"]
        if pos:
            parts.append(cs.Padding(pos))
        return cs.ByteSwapped(cs.BitStruct(*parts))

    def compiled(self):
        """construct's compiled form (built lazily: compiling costs ~100 ms)."""
        if self._compiled is None:
            self._compiled = self._construct.compile()
        return self._compiled

    def _check_len(self, data) -> None:
        if len(data) != self.size:
            raise PdoLengthError(self.device, self.direction, self.size, len(data))

    def decode(self, data, parser=None) -> dict:
        """bytes -> record via construct (pass `parser=codec.compiled()` for the compiled form)."""
        self._check_len(data)
        parsed = (parser or self._construct).parse(bytes(data))
        rec: dict[str, Any] = {}
        for f in self.fields:
            name = f["name"]
            rec[name] = parsed[name]
            for b in f.get("bits", ()):
                rec[b["name"]] = parsed[f"_{name}_bits"][b["name"]]
        for name in self._float:
            rec[name] = float(rec[name])
        return {n: rec[n] for n in self.names}

    def encode(self, values: Mapping[str, Any], builder=None) -> bytes:
        """record -> bytes via construct; missing fields are 0."""
        try:
            words = self._words_from(values)
        except (TypeError, ValueError, OverflowError) as exc:
            if isinstance(exc, PdoValueError):
                raise
            raise PdoValueError(f"{self.device} {self.direction}: {exc}") from None
        self._check_floats(words)
        try:
            return (builder or self._construct).build(words)
        except (cs.ConstructError, struct.error, TypeError, OverflowError, ValueError) as exc:
            raise self._value_error(words, exc) from None

    def _check_floats(self, words: Mapping[str, Any]) -> None:
        for name, limit in self._float_max:
            value = words.get(name, 0)
            try:
                finite = -limit <= value <= limit        # False for NaN
            except TypeError:
                finite = False
            if not finite:
                raise PdoValueError(f"{self.device} {self.direction}: {name}={value!r} is not a finite "
                                    f"{self._float_type[name]}")

    # ---- fast path -----------------------------------------------------------------------
    # decode_fast / encode_fast are specialised per layout: straight-line Python source is
    # generated once (like namedtuple does) so a cycle costs one struct call plus one dict
    # display -- no per-field loops. Field names are validated identifiers, and are only
    # ever embedded as repr() string literals.
    def _build_fast_paths(self) -> None:
        env: dict[str, Any] = {"_unpack": self._struct.unpack, "_pack": self._struct.pack,
                               "_struct_error": struct.error, "_len_error": self._len_error,
                               "_value_error": self._value_error, "_bits_error": self._bits_error,
                               "_check_floats": self._check_floats, "_PdoValueError": PdoValueError,
                               "_bit_value": self._bit_value}
        exec(compile(self._decode_source(), f"<pdo decode {self.device} {self.direction}>", "exec"), env)
        exec(compile(self._encode_source(), f"<pdo encode {self.device} {self.direction}>", "exec"), env)
        self.decode_fast: Callable[[bytes], dict[str, Any]] = env["decode_fast"]
        self.encode_fast: Callable[[Mapping[str, Any]], bytes] = env["encode_fast"]

    def _decode_source(self) -> str:
        vals = ", ".join(f"v{i}" for i in range(len(self.fields)))
        items = []
        for i, f in enumerate(self.fields):
            items.append(f"{f['name']!r}: v{i}")
            for b in f.get("bits", ()):
                mask = (1 << b["width"]) - 1
                if b["width"] == 1:      # a flag: test its bit in place, no shift
                    items.append(f"{b['name']!r}: (v{i} & {1 << b['shift']}) != 0")
                    continue
                expr = f"(v{i} >> {b['shift']}) & {mask}" if b["shift"] else f"v{i} & {mask}"
                items.append(f"{b['name']!r}: {expr}")
        return (f"def decode_fast(data):\n"
                f"    if len(data) != {self.size}:\n"
                f"        _len_error(data)\n"
                f"    {vals}, = _unpack(data)\n"
                f"    return {{{', '.join(items)}}}\n")

    def _encode_source(self) -> str:
        lines = ["def encode_fast(values):", "    get = values.get", "    try:"]
        args = []
        for i, f in enumerate(self.fields):
            bits = f.get("bits", ())
            if f["type"] in _FLOAT_TYPES:
                # Not finite (NaN compares False) or beyond the type: one PdoValueError.
                limit = _FLOAT_MAX[f["type"]]
                lines.append(f"        f{i} = get({f['name']!r}, 0)")
                lines.append(f"        if not -{limit!r} <= f{i} <= {limit!r}:")
                lines.append(f"            _check_floats({{{f['name']!r}: f{i}}})")
                args.append(f"f{i}")
                continue
            if not bits:
                args.append(f"get({f['name']!r}, 0)")
                continue
            keys = ", ".join(repr(b["name"]) for b in bits)
            lines.append(f"        w{i} = get({f['name']!r}, 0)")
            lines.append(f"        if any(k in values for k in ({keys},)):")
            lines.append(f"            w{i} = 0")
            for b in bits:
                lines.append(f"            b = _bit_value({b['name']!r}, get({b['name']!r}, 0), {b['width']})")
                lines.append(f"            w{i} |= b << {b['shift']}" if b["shift"] else f"            w{i} |= b")
            args.append(f"w{i}")
        lines.append(f"        return _pack({', '.join(args)})")
        lines.append("    except _PdoValueError:")
        lines.append("        raise")
        lines.append("    except (_struct_error, TypeError, OverflowError, ValueError) as exc:")
        lines.append(f"        raise _value_error({{n: get(n, 0) for n in {self.words!r}}}, exc) from None")
        return "\n".join(lines) + "\n"

    def _len_error(self, data) -> None:
        raise PdoLengthError(self.device, self.direction, self.size, len(data))

    def _bit_value(self, name: str, value, width: int) -> int:
        """A sub-field's value as an int that fits `width` bits, or one PdoValueError."""
        try:
            b = int(value)
        except (TypeError, ValueError, OverflowError):
            raise PdoValueError(f"{self.device} {self.direction}: {name}={value!r} is not an integer") from None
        if b & ~((1 << width) - 1):
            self._bits_error(name, value, width)
        return b

    def _bits_error(self, name: str, value, width: int) -> None:
        raise PdoValueError(f"{self.device} {self.direction}: {name}={value!r} does not fit {width} bit(s)")

    # ---- shared helpers ------------------------------------------------------------------
    def _words_from(self, values: Mapping[str, Any]) -> dict:
        """Top-level values; a word with sub-fields is built from them if any key is given."""
        words = {n: values.get(n, 0) for n in self.words}
        for n in self._float:
            if isinstance(words[n], int):
                words[n] = float(words[n])
        built: dict[str, int] = {}
        for word, _pos, name, shift, mask, _is_bool in self._bits:
            if name in values:
                v = self._bit_value(name, values[name], mask.bit_length())
                built[word] = built.get(word, 0) | (v << shift)
        words.update(built)
        return words

    def _value_error(self, words: Mapping[str, Any], exc: Exception) -> PdoValueError:
        for f in self.fields:
            try:
                struct.pack("<" + _STRUCT_CHAR[f["type"]], words[f["name"]])
            except (struct.error, TypeError, OverflowError, ValueError):
                return PdoValueError(f"{self.device} {self.direction}: {f['name']}={words[f['name']]!r} "
                                     f"does not fit {f['type']}")
        return PdoValueError(f"{self.device} {self.direction}: {exc}")

    def defaults(self) -> dict:
        """Record of zeros, typed as decode() returns them."""
        return self.decode_fast(bytes(self.size))

    def __repr__(self) -> str:
        return f"Codec({self.device!r}, {self.direction!r}, size={self.size})"
