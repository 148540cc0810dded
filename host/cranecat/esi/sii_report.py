"""What an SII image contains, for people and for scripts (`cranecat eeprom decode / dump`).

`report(image)` turns the parse of cranecat.esi.sii into a plain, JSON-ready dict: header
fields with the stored and the computed CRC, the strings, the General / FMMU / SyncM /
TxPDO / RxPDO / DC categories with names resolved. `render(report)` prints that dict as
text; `hexdump(image)` shows the raw words with their word addresses, as eepromtool does.
"""
from __future__ import annotations

from cranecat.esi import sii
from cranecat.esi.datatypes import BY_COE_CODE
from cranecat.esi.model import FMMU_USAGE, PHYSICS_PORT_CODES, SM_KINDS

FMMU_NAMES = {code: text for text, code in FMMU_USAGE.items()} | {0: "unused"}
SM_TYPE_NAMES = {code: text for code, text in SM_KINDS.values()} | {0: "unused"}
PORT_NAMES = {code: letter for letter, code in PHYSICS_PORT_CODES.items()} | {0: "-"}
MAILBOX_PROTOCOLS = ((0x01, "AoE"), (0x02, "EoE"), (0x04, "CoE"), (0x08, "FoE"), (0x10, "SoE"),
                     (0x20, "VoE"))


def type_name(code: int) -> str:
    """ETG.1000.6 data-type code as its name (0 = a gap entry)."""
    if code == 0:
        return ""
    dtype = BY_COE_CODE.get(code)
    return dtype.name if dtype else f"0x{code:04X}"


def mailbox_protocols(mask: int) -> list[str]:
    return [name for bit, name in MAILBOX_PROTOCOLS if mask & bit]


def _hex(value: int, digits: int = 8) -> str:
    return f"0x{value:0{digits}X}"


def _pdo(pdo: sii.SiiPdo) -> dict:
    bit = 0
    entries = []
    for e in pdo.entries:
        entries.append({"index": _hex(e.index, 4), "subindex": e.subindex, "name": e.name,
                        "type": type_name(e.data_type), "bit_len": e.bit_len,
                        "bit_offset": bit, "gap": e.index == 0})
        bit += e.bit_len
    return {"index": _hex(pdo.index, 4), "name": pdo.name, "sm": pdo.sm, "dc_sync": pdo.dc_sync,
            "flags": _hex(pdo.flags, 4), "bit_len": pdo.bit_len, "entries": entries}


def report(image: bytes) -> dict:
    """The decoded image as a dict of plain values (hex numbers as '0x..' strings)."""
    img = sii.parse(image)
    out: dict = {
        "bytes": len(image),
        "header": {
            "config_data": img.config_data.hex().upper(),
            "crc": {"stored": _hex(img.crc, 2), "computed": _hex(sii.crc8(img.config_data), 2),
                    "ok": img.crc_ok},
            "vendor_id": _hex(img.vendor_id), "product_code": _hex(img.product_code),
            "revision": _hex(img.revision), "serial": img.serial,
            "bootstrap_mailbox": _mailbox(img.bootstrap_mailbox),
            "standard_mailbox": _mailbox(img.standard_mailbox),
            "mailbox_protocols": mailbox_protocols(img.mailbox_protocol),
            "eeprom_kbit": img.size_word + 1, "eeprom_bytes": img.eeprom_bytes,
            "version": img.version,
        },
        "categories": [{"type": c.type, "name": c.name, "word": c.offset // 2 - 2, "words": c.words}
                       for c in img.categories],
        "end_word": img.end_offset // 2 - 1,
        "strings": list(img.strings),
        "general": None,
        "fmmu": [FMMU_NAMES.get(u, _hex(u, 2)) for u in img.fmmu],
        "syncm": [{"index": i, "start": _hex(s.start, 4), "length": s.length,
                   "control": _hex(s.control, 2), "enable": s.enable,
                   "type": SM_TYPE_NAMES.get(s.type, _hex(s.type, 2))} for i, s in enumerate(img.syncm)],
        "txpdo": [_pdo(p) for p in img.txpdo],
        "rxpdo": [_pdo(p) for p in img.rxpdo],
        "dc": [{"name": d.name, "description": d.description, "assign_activate": _hex(d.assign_activate, 4),
                "cycle_time_sync0": d.cycle_time_sync0, "shift_time_sync0": d.shift_time_sync0,
                "shift_time_sync1": d.shift_time_sync1} for d in img.dc],
    }
    g = img.general
    if g is not None:
        out["general"] = {
            "group": img.string(g.group_idx, ""), "image": img.string(g.image_idx, ""),
            "order": img.string(g.order_idx, ""), "name": img.string(g.name_idx, ""),
            "group_name": img.string(g.group_name_idx, ""),
            "coe_details": _hex(g.coe_details, 2), "foe_details": _hex(g.foe_details, 2),
            "eoe_details": _hex(g.eoe_details, 2), "flags": _hex(g.flags, 2),
            "current_on_ebus_ma": g.current_on_ebus,
            "ports": "".join(PORT_NAMES.get((g.physical_port >> (4 * i)) & 0xF, "?") for i in range(4)),
        }
    return out


def _mailbox(words: tuple[int, int, int, int]) -> dict:
    rx_offset, rx_size, tx_offset, tx_size = words
    return {"rx_offset": _hex(rx_offset, 4), "rx_size": rx_size,
            "tx_offset": _hex(tx_offset, 4), "tx_size": tx_size}


def render(rep: dict) -> str:
    """`report()` as readable text."""
    h = rep["header"]
    crc = h["crc"]
    lines = [
        f"SII image, {rep['bytes']} bytes (EEPROM {h['eeprom_kbit']} kbit, SII version {h['version']})",
        f"  config data   {h['config_data']}",
        f"  header CRC    {crc['stored']} ({'ok' if crc['ok'] else 'BAD, computed ' + crc['computed']})",
        f"  identity      vendor {h['vendor_id']}  product {h['product_code']}  "
        f"revision {h['revision']}  serial {h['serial']}",
        f"  mailbox       {_mailbox_text(h)}",
        "  categories    " + (", ".join(f"{c['name']}@0x{c['word']:04X}({c['words']}w)" for c in rep["categories"])
                              or "none") + f", end@0x{rep['end_word']:04X}",
        f"Strings ({len(rep['strings'])})",
    ]
    lines += [f"  {i:3d}  {text}" for i, text in enumerate(rep["strings"], 1)]
    g = rep["general"]
    if g is not None:
        lines += ["General",
                  f"  name {g['name']!r}  order {g['order']!r}  group {g['group']!r} ({g['group_name']!r})",
                  f"  CoE {g['coe_details']}  FoE {g['foe_details']}  EoE {g['eoe_details']}  "
                  f"flags {g['flags']}  E-bus current {g['current_on_ebus_ma']} mA  ports {g['ports']}"]
    lines.append("FMMU  " + (", ".join(f"{i}:{u}" for i, u in enumerate(rep["fmmu"])) or "none"))
    lines.append("SyncM")
    lines += [f"  SM{s['index']}  start {s['start']}  length {s['length']:3d}  control {s['control']}  "
              f"enable {s['enable']}  {s['type']}" for s in rep["syncm"]]
    for key, title in (("txpdo", "TxPDO"), ("rxpdo", "RxPDO")):
        for p in rep[key]:
            lines.append(f"{title} {p['index']} {p['name']!r}  SM{p['sm']}  {p['bit_len']} bits "
                         f"({p['bit_len'] // 8} B)  flags {p['flags']}")
            for e in p["entries"]:
                where = f"{e['bit_offset'] // 8:3d}.{e['bit_offset'] % 8}"
                if e["gap"]:
                    lines.append(f"    {where}  {'(gap)':<14} {'':<24} {'':<6} {e['bit_len']:3d} bit")
                else:
                    lines.append(f"    {where}  {e['index']}:{e['subindex']:02X}{'':<6} {e['name']:<24} "
                                 f"{e['type']:<6} {e['bit_len']:3d} bit")
    for d in rep["dc"]:
        lines.append(f"DC  {d['name']!r}  assign {d['assign_activate']}  sync0 cycle {d['cycle_time_sync0']}")
    return "\n".join(lines)


def _mailbox_text(h: dict) -> str:
    mb = h["standard_mailbox"]
    if not mb["rx_size"] and not mb["tx_size"]:
        return "none"
    protos = "/".join(h["mailbox_protocols"]) or "no protocol"
    return (f"{protos}: out {mb['rx_offset']}+{mb['rx_size']}, in {mb['tx_offset']}+{mb['tx_size']}")


def hexdump(image: bytes, words_per_line: int = 8) -> str:
    """Hex dump with word addresses: `0x0040: 000A 00B1 ...  |ascii|` (words little-endian)."""
    lines = []
    step = 2 * words_per_line
    for pos in range(0, len(image), step):
        chunk = image[pos:pos + step]
        padded = chunk + b"\xff" * (len(chunk) % 2)
        words = " ".join(f"{padded[i] | padded[i + 1] << 8:04X}" for i in range(0, len(padded), 2))
        text = "".join(chr(b) if 32 <= b < 127 else "." for b in chunk)
        lines.append(f"0x{pos // 2:04X}: {words:<{5 * words_per_line - 1}}  |{text}|")
    return "\n".join(lines)
