"""Generate the Markdown protocol table (docs/rokad_protocol.md) from config/rokad.dbc.

Usage: ``rokad_dbc_doc [DBC] [-o docs/rokad_protocol.md]`` (or
``python -m rokad_driver.core.dbc_doc``). test_dbc_doc.py fails when the committed document
differs from what this generator prints, so the table cannot drift from the DBC.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import cantools

from rokad_driver.core.protocol import default_dbc_path


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return f"{value:g}" if isinstance(value, float) else str(value)


def render(dbc_path: Path) -> str:
    """Return the Markdown document for ``dbc_path``."""
    db: Any = cantools.database.load_file(str(dbc_path))
    lines = [
        "# ROKAD CAN protocol",
        "",
        f"Generated from `config/{dbc_path.name}` by `rokad_dbc_doc` "
        "(rokad_driver/core/dbc_doc.py): do not edit by hand.",
        "",
        "Classic CAN 2.0A (11-bit ids, 8 data bytes), Intel byte order, default 1 Mbit/s. "
        "The lowest id wins arbitration, so ESTOP (0x001) has the highest priority, then the "
        "host command, the device status and the heartbeats. Every frame carries a 4-bit "
        "rolling `Counter` (+1 mod 16 per frame of the same id; a repeat means a frozen sender, "
        "a gap lost frames) and a `CRC` in byte 7: CRC-8 SAE J1850 (poly 0x1D, init 0xFF, "
        "xor-out 0xFF) over the two little-endian bytes of the id followed by bytes 0..6. "
        "Fault bits in `FaultFlags` have the values of slip_msgs/RokadState `FAULT_*`.",
        "",
    ]
    lines += [
        "## Frames",
        "",
        "| id | name | sender(s) | DLC | cycle [ms] | description |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for m in sorted(db.messages, key=lambda m: m.frame_id):
        cycle = _fmt(m.cycle_time) if m.cycle_time else "event"
        lines.append(f"| 0x{m.frame_id:03X} | {m.name} | {', '.join(m.senders)} | {m.length} "
                     f"| {cycle} | {m.comment or ''} |")
    for m in sorted(db.messages, key=lambda m: m.frame_id):
        lines += [
            "",
            f"## 0x{m.frame_id:03X} {m.name}",
            "",
            "| signal | start bit | length | signed | scale | offset | min | max | unit "
            "| values | description |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for s in sorted(m.signals, key=lambda s: s.start):
            choices = ""
            if s.choices:
                choices = ", ".join(f"{k} {v}" for k, v in sorted(s.choices.items()))
            desc = s.comment or ""
            if s.name == "Counter":
                desc = desc or "rolling counter, +1 mod 16 per frame of this id"
            if s.name == "CRC":
                desc = desc or "CRC-8 SAE J1850 over id (2 bytes LE) + bytes 0..6"
            lines.append(
                f"| {s.name} | {s.start} | {s.length} | {'yes' if s.is_signed else 'no'} "
                f"| {_fmt(s.scale)} | {_fmt(s.offset)} | {_fmt(s.minimum)} | {_fmt(s.maximum)} "
                f"| {s.unit or ''} | {choices} | {desc} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    """CLI entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dbc", nargs="?", type=Path, default=None, help="rokad.dbc")
    parser.add_argument("-o", "--output", type=Path, default=None, help="write to this file")
    args = parser.parse_args(argv)
    text = render(args.dbc or default_dbc_path())
    if args.output:
        args.output.write_text(text, encoding="utf-8")
    else:
        print(text, end="")


if __name__ == "__main__":
    main()
