"""Render the firmware header (firmware/lib/pdo/cranecat_pdo.h) from a Segment.

Packed structs whose members are the YAML entry names, offset/size/identity/limit
macros (each struct layout static_assert'ed against them) and X-macros so generic
firmware code (diag printing) can walk every field. Valid C99/C11 and C++11; avr-gcc
5.4 and host gcc.
"""
from __future__ import annotations

from cranecat.esi.model import DIRECTIONS, Device, Entry, Pdo, Segment

GUARD = "CRANECAT_PDO_H"


def prefix(device: Device, direction: str) -> str:
    return f"CC_{device.key.upper()}_{direction.upper()}"


def struct_name(device: Device, direction: str) -> str:
    return f"cc_{device.key}_{direction}_t"


def limit_group(pdo: Pdo) -> str:
    """Name of the limited-channel group: shared `word_` prefix of limited entries (servo_*)."""
    names = [e.name for e in pdo.entries if e.has_limits]
    heads = {n.split("_", 1)[0] for n in names if "_" in n}
    if len(heads) == 1 and all("_" in n for n in names):
        return heads.pop().upper()
    return "LIMITED"


def _hex_mask(value: int, word_bits: int) -> str:
    digits = word_bits // 4
    suffix = "u" if word_bits <= 16 else ("UL" if word_bits <= 32 else "ULL")
    return f"0x{value:0{digits}X}{suffix}"


def _c_number(value, entry: Entry) -> str:
    if entry.type.kind == "float":
        text = repr(float(value))
        return text + ("f" if entry.type.name == "REAL" else "")
    suffix = "UL" if entry.type.bits > 16 and not entry.type.signed else ("L" if entry.type.bits > 16 else "")
    return f"{value}{suffix}"


def _comment(text: str) -> str:
    """Text safe inside /* ... */ on one line (a #define must not span lines)."""
    return " ".join(text.replace("*/", "* /").split())


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _macros_for_pdo(device: Device, pdo: Pdo) -> list[tuple[str, str, str]]:
    """(name, value, comment) for every #define of one PDO direction."""
    p = prefix(device, pdo.direction)
    out = [(f"{p}_SIZE", str(pdo.size), "bytes")]
    for e in pdo.entries:
        out.append((f"{p}_OFFSET_{e.name.upper()}", str(e.offset), f"{e.type.name}{' ' + e.unit if e.unit else ''}"))
    for e in pdo.entries:
        for b in e.bits:
            base = f"{p}_{e.name.upper()}_{b.name.upper()}"
            out.append((f"{base}_SHIFT", str(b.shift), ""))
            out.append((f"{base}_WIDTH", str(b.width), ""))
            out.append((f"{base}_MASK", _hex_mask(b.mask, e.type.bits), "already shifted"))
    limited = [e for e in pdo.entries if e.has_limits]
    for e in limited:
        base = f"{p}_{e.name.upper()}"
        for key in ("min", "max", "neutral"):
            out.append((f"{base}_{key.upper()}", _c_number(getattr(e, key), e), e.unit))
    if limited:
        group = limit_group(pdo)
        rows = ", ".join("{" + ",".join(_c_number(getattr(e, k), e) for k in ("min", "max", "neutral")) + "}"
                         for e in limited)
        out.append((f"{p}_{group}_COUNT", str(len(limited)), ""))
        out.append((f"{p}_{group}_LIMITS", "{ " + rows + " }", "{min,max,neutral}, entry order"))
    return out


def _device_macros(segment: Segment, device: Device) -> list[tuple[str, str, str]]:
    d = f"CC_{device.key.upper()}"
    return [
        (f"{d}_PRODUCT_CODE", f"0x{device.product_code:08X}UL", device.name),
        (f"{d}_REVISION", f"0x{device.revision:08X}UL", ""),
        (f"{d}_POSITION", str(device.position), "bus position"),
    ]


GLOBAL_MACROS = ("CC_VENDOR_ID", GUARD, "CC_STATIC_ASSERT", "CC_PDO_CAT", "CC_PDO_CAT2")


def device_macro_names(segment: Segment, dev: Device) -> list[str]:
    """Every macro the header defines for `dev` (used to reject name collisions)."""
    names = [m[0] for m in _device_macros(segment, dev)]
    for direction in DIRECTIONS:
        pdo = dev.pdo(direction)
        if pdo is not None:
            p = prefix(dev, direction)
            names += [m[0] for m in _macros_for_pdo(dev, pdo)] + [f"{p}_FIELDS", f"{p}_BITS"]
    return names


def _define(name: str, value: str, comment: str = "") -> str:
    line = f"#define {name} {value}"
    if comment:
        line = f"{line:<60} /* {_comment(comment)} */"
    return line


def _struct(device: Device, pdo: Pdo) -> list[str]:
    lines = ["typedef struct __attribute__((packed)) {"]
    for e in pdo.entries:
        note = e.description or ""
        if e.bits:
            note = (note + "; " if note else "") + "bits: " + ", ".join(
                f"{b.name}@{b.shift}" + (f"/{b.width}" if b.width > 1 else "") for b in e.bits)
        member = f"    {e.type.c_type} {e.name};"
        lines.append(f"{member:<40} /* +{e.offset} {_comment(note)} */" if note else f"{member:<40} /* +{e.offset} */")
    lines.append(f"}} {struct_name(device, pdo.direction)};")
    return lines


def _asserts(device: Device, pdo: Pdo) -> list[str]:
    p, s = prefix(device, pdo.direction), struct_name(device, pdo.direction)
    lines = [f'CC_STATIC_ASSERT(sizeof({s}) == {p}_SIZE, "{s} size");']
    for e in pdo.entries:
        lines.append(f'CC_STATIC_ASSERT(offsetof({s}, {e.name}) == {p}_OFFSET_{e.name.upper()}, "{s}.{e.name}");')
    return lines


def _xmacros(device: Device, pdo: Pdo) -> list[str]:
    p = prefix(device, pdo.direction)
    fields = [f"    X({e.name}, {e.type.name}, {e.offset}, {_c_string(e.unit)})" for e in pdo.entries]
    bits = [f"    X({e.name}, {b.name}, {b.shift}, {b.width})" for e in pdo.entries for b in e.bits]
    lines = [f"/* X(name, type, offset, unit) for every member of {struct_name(device, pdo.direction)} */",
             f"#define {p}_FIELDS(X) \\"]
    lines += [f + " \\" for f in fields[:-1]] + [fields[-1]]
    lines.append("/* X(word, name, shift, width) for every bit field */")
    if bits:
        lines.append(f"#define {p}_BITS(X) \\")
        lines += [b + " \\" for b in bits[:-1]] + [bits[-1]]
    else:
        lines.append(f"#define {p}_BITS(X)")
    return lines


def render(segment: Segment, source_name: str) -> str:
    out = [
        f"/* cranecat_pdo.h: GENERATED by `cranecat gen` from {_comment(source_name)}. Do not edit. */",
        "/* Directions are the slave's view: tx = slave -> master, rx = master -> slave. */",
        f"#ifndef {GUARD}",
        f"#define {GUARD}",
        "",
        "#include <stddef.h>",
        "#include <stdint.h>",
        "",
        "#if defined(__cplusplus)",
        "#define CC_STATIC_ASSERT(cond, msg) static_assert(cond, msg)",
        "#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L",
        "#define CC_STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)",
        "#else",
        "#define CC_PDO_CAT2(a, b) a##b",
        "#define CC_PDO_CAT(a, b) CC_PDO_CAT2(a, b)",
        "#define CC_STATIC_ASSERT(cond, msg) typedef char CC_PDO_CAT(cc_static_assert_, __LINE__)[(cond) ? 1 : -1]",
        "#endif",
        "",
        _define("CC_VENDOR_ID", f"0x{segment.vendor_id:08X}UL", segment.vendor_name),
    ]
    for dev in segment.devices:
        out += ["", f"/* ---- {dev.key}: {dev.name} ({_comment(dev.description)}) ---- */" if dev.description
                else f"/* ---- {dev.key}: {dev.name} ---- */"]
        out += [_define(*m) for m in _device_macros(segment, dev)]
        for direction in DIRECTIONS:
            pdo = dev.pdo(direction)
            if pdo is None:
                continue
            out += ["", f"/* {dev.key} {direction}: PDO 0x{pdo.index:04X} '{_comment(pdo.name)}', "
                        f"object 0x{pdo.object_index:04X} */"]
            out += _struct(dev, pdo)
            out += [_define(*m) for m in _macros_for_pdo(dev, pdo)]
            out += _asserts(dev, pdo)
            out += _xmacros(dev, pdo)
    out += ["", f"#endif /* {GUARD} */", ""]
    return "\n".join(out)
