"""rich renderables for the live view (pure: state in, renderable out)."""
from __future__ import annotations

import time

from rich.console import Group
from rich.table import Table
from rich.text import Text

from .monitor import Monitor

GOOD, BAD, WARN, DIM = "green", "bold red", "yellow", "dim"

# AS5600 magnet codes (health.encN_magnet), as in esi/slaves.yaml.
MAGNET = {0: "ok", 1: "weak", 2: "strong", 3: "none"}


def bit_style(name: str, value: int) -> tuple[str, str]:
    """(text, style) of one bit sub-field: *_ok/valid/fresh are good when set,
    *_magnet is an enumeration (0 good), every other flag is a fault when set."""
    if name.endswith("_magnet"):
        return MAGNET.get(value, str(value)), GOOD if value == 0 else (WARN if value in (1, 2) else BAD)
    if name.endswith(("_ok", "_valid", "valid", "_fresh")):
        return ("yes" if value else "NO"), GOOD if value else (DIM if name.endswith("_fresh") else BAD)
    return ("SET" if value else "-"), BAD if value else GOOD


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4f}"
    return str(v)


def values_table(m: Monitor, now: float) -> Table:
    t = Table(title="values", title_justify="left", expand=False, pad_edge=False)
    t.add_column("field")
    t.add_column("value", justify="right")
    t.add_column("unit")
    sch = m.schemas.get(m.device) if m.device else None
    names = list(sch.names) if sch else list(m.values)
    names += [k for k in m.values if k not in names]
    for name in names:
        v = m.values.get(name)
        if v is None:
            t.add_row(name, Text("—", DIM), "")
            continue
        style = "" if v.plausible else BAD
        text = _fmt(v.value) if v.value is not None else v.text
        if not v.plausible:
            text += " (!)"
        if name in m.bits:
            text = f"{v.value} (0x{v.value:04X})" if isinstance(v.value, int) else text
        stale = now - v.host_time > 2.0
        t.add_row(name, Text(text, DIM if stale else style), v.unit)
        for bit, bv in m.bits.get(name, {}).items():
            label, bstyle = bit_style(bit, bv)
            t.add_row(Text(f"  .{bit}", DIM), Text(label, bstyle), "")
    return t


def side_tables(m: Monitor, now: float) -> Group:
    esc = Table(title="ESC", title_justify="left", show_header=False, pad_edge=False)
    esc.add_column("k")
    esc.add_column("v")
    if m.esc:
        al = m.esc.get("al", "?")
        esc.add_row("AL state", Text(al.upper(), GOOD if al == "op" else WARN))
        err = m.esc.get("al_err", "0") != "0"
        esc.add_row("AL error", Text(f"{'yes' if err else 'no'} {m.esc.get('al_code', '')}", BAD if err else GOOD))
        wd = m.esc.get("wd", "?")
        esc.add_row("watchdog", Text(wd, GOOD if wd == "ok" else BAD))
    else:
        esc.add_row("AL state", Text("unknown", DIM))

    loop = Table(title="loop", title_justify="left", show_header=False, pad_edge=False)
    loop.add_column("k")
    loop.add_column("v", justify="right")
    labels = (("cps", "cycles/s", ""), ("worst_us", "worst iter", "us"), ("avg_us", "mean iter", "us"),
              ("i2c_us", "I2C/iter", "us"), ("i2c_pct", "I2C load", "%"), ("i2c_errors", "I2C errors", ""),
              ("dropped", "dropped lines", ""), ("rx_bad", "bad requests", ""), ("rate", "VAL rate", "Hz"))
    for key, label, unit in labels:
        if key in m.stats:
            val = m.stats[key]
            style = BAD if key in ("dropped", "i2c_errors", "rx_bad") and val not in ("0", "") else ""
            loop.add_row(label, Text(f"{val} {unit}".strip(), style))

    rates = Table(title="host", title_justify="left", show_header=False, pad_edge=False)
    rates.add_column("k")
    rates.add_column("v", justify="right")
    for tag in sorted(m.rates):
        rates.add_row(f"{tag} lines/s", f"{m.rate_hz(tag, now):.1f}")
    c = m.counters
    for name, count in c.as_dict().items():
        if name in ("bytes", "lines") or count:
            bad = name not in ("bytes", "lines", "slave_dropped")
            rates.add_row(name, Text(str(count), BAD if bad and count else ""))
    return Group(esc, loop, rates)


def events_table(m: Monitor, limit: int = 8) -> Table:
    t = Table(title="last events", title_justify="left", pad_edge=False)
    t.add_column("slave ms", justify="right")
    t.add_column("what")
    t.add_column("state")
    t.add_column("detail")
    for ev in list(m.events)[-limit:]:
        if ev.get("kind") == "esc":
            t.add_row(str(ev["ms"]), "esc", Text(ev.get("al", "?"), GOOD if ev.get("al") == "op" else WARN),
                      f"code {ev.get('al_code', '')} wd {ev.get('wd', '')}")
        else:
            st = ev.get("state", "?")
            style = GOOD if st == "ok" else (WARN if st in ("degraded", "reinit") else BAD)
            t.add_row(str(ev["ms"]), ev.get("src", "?"), Text(st, style),
                      f"err {ev.get('err', '')} detail {ev.get('detail', '')}")
    return t


def render(m: Monitor, link_text: str, link_ok: bool, now: float | None = None,
           live: bool = True) -> Group:
    now = time.monotonic() if now is None else now
    ident = m.identity
    head = Text()
    head.append("cranecat diag  ", "bold")
    head.append(link_text, GOOD if link_ok else BAD)
    if ident:
        head.append(f"\n{ident.get('dev', '?')} on {ident.get('board', '?')}  fw {ident.get('fw', '?')}"
                    f" ({ident.get('git', '?')})  product {ident.get('product', '?')} rev {ident.get('rev', '?')}"
                    f"  flags {ident.get('flags', '')}")
    elif m.device:
        head.append(f"\n{m.device} (no ID line yet)", DIM)
    grid = Table.grid(padding=(0, 3))
    grid.add_column()
    grid.add_column()
    grid.add_row(values_table(m, now), side_tables(m, now))
    parts = [head, grid, events_table(m)]
    if m.seed_firmware:
        parts.append(Text("seed firmware detected: it prints unframed values at 9600 baud; "
                          "flash the cranecat firmware", WARN))
    elif m.baud_suspect:
        parts.append(Text(f"{m.counters.bytes} bytes, no valid line: wrong baud rate?", WARN))
    for w in list(m.warnings)[-3:]:
        parts.append(Text(w, WARN))
    if live:
        parts.append(Text("Ctrl-C to quit", DIM))
    return Group(*parts)  # type: ignore[arg-type]   # Table and Text are renderables
