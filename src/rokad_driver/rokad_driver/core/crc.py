"""CRC-8 SAE J1850 (the AUTOSAR E2E profile 1 CRC) with a 256-entry table.

Choice: a 20-line table implementation instead of importing ``crccheck``. crccheck is only a
transitive dependency of cantools (not pinned by us, untyped for mypy), and the firmware side of
a real device implements exactly this table in C, so the host code should read the same. The
unit test checks this table against crccheck's ``Crc8SaeJ1850`` as an independent reference and
the standard check value CRC("123456789") = 0x4B.

Parameters: polynomial x^8 + x^4 + x^3 + x^2 + 1 (0x1D), init 0xFF, no reflection, final
XOR 0xFF. Hamming distance 4 up to 119 data bits, so it detects every 1-3 bit error in our
72-bit protected data (2 id bytes + 7 payload bytes).
"""

from __future__ import annotations

POLY = 0x1D
INIT = 0xFF
XOR_OUT = 0xFF


def _make_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ POLY) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_TABLE = _make_table()


def crc8_sae_j1850(data: bytes | bytearray) -> int:
    """Return the CRC-8 SAE J1850 of ``data``.

    Args:
        data: bytes to protect.

    Returns:
        The CRC in 0..255.
    """
    crc = INIT
    for byte in data:
        crc = _TABLE[crc ^ byte]
    return crc ^ XOR_OUT
