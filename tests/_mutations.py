"""Byte-level damage shared by the property tests of result files and study batch files."""

from __future__ import annotations


def damage_bytes(data: bytes, kind: str, where: float, value: int) -> bytes | None:
    """Truncate ``data`` at the fraction ``where``, or flip bits ``value`` of the byte there.

    Returns ``None`` for any other ``kind`` (the caller's own, structural mutations).
    """
    if kind == "truncate":
        return data[: int(where * len(data))]
    if kind == "flip":
        position = min(int(where * len(data)), len(data) - 1)
        return data[:position] + bytes([data[position] ^ value]) + data[position + 1 :]
    return None
