"""Reads back the scene of a Meshcat static page (for tests of drake_grasp.viz).

``Meshcat.StaticHtml()`` embeds each scene command as a base64 msgpack blob
(``fetch("data:application/octet-binary;base64,...")``). This decodes them with a minimal
msgpack reader (no dependency), so tests can check what a page really contains.
"""

from __future__ import annotations

import base64
import re
import struct

import numpy as np

_BLOB = re.compile(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)')


class _Reader:
    def __init__(self, data: bytes):
        self.d, self.i = data, 0

    def take(self, n: int) -> bytes:
        out = self.d[self.i:self.i + n]
        self.i += n
        return out

    def uint(self, n: int) -> int:
        return int.from_bytes(self.take(n), "big")

    def read(self):  # noqa: C901 - a flat dispatch on the msgpack type byte
        b = self.take(1)[0]
        if b <= 0x7F:
            return b
        if b >= 0xE0:
            return b - 0x100
        if 0x80 <= b <= 0x8F:
            return self.map(b & 0x0F)
        if 0x90 <= b <= 0x9F:
            return [self.read() for _ in range(b & 0x0F)]
        if 0xA0 <= b <= 0xBF:
            return self.take(b & 0x1F).decode()
        simple = {0xC0: None, 0xC2: False, 0xC3: True}
        if b in simple:
            return simple[b]
        if b in (0xC4, 0xC5, 0xC6):
            return self.take(self.uint(1 << (b - 0xC4)))
        if b in (0xC7, 0xC8, 0xC9):
            n = self.uint(1 << (b - 0xC7))
            return ("ext", self.take(1)[0], self.take(n))
        if b == 0xCA:
            return struct.unpack(">f", self.take(4))[0]
        if b == 0xCB:
            return struct.unpack(">d", self.take(8))[0]
        if 0xCC <= b <= 0xCF:
            return self.uint(1 << (b - 0xCC))
        if 0xD0 <= b <= 0xD3:
            n = 1 << (b - 0xD0)
            return int.from_bytes(self.take(n), "big", signed=True)
        if 0xD4 <= b <= 0xD8:
            n = 1 << (b - 0xD4)
            return ("ext", self.take(1)[0], self.take(n))
        if b in (0xD9, 0xDA, 0xDB):
            return self.take(self.uint(1 << (b - 0xD9))).decode()
        if b in (0xDC, 0xDD):
            return [self.read() for _ in range(self.uint(2 if b == 0xDC else 4))]
        if b in (0xDE, 0xDF):
            return self.map(self.uint(2 if b == 0xDE else 4))
        raise ValueError(f"unsupported msgpack byte 0x{b:02x} at {self.i - 1}")

    def map(self, n: int) -> dict:
        return {self.read(): self.read() for _ in range(n)}


def commands(html: str) -> list[dict]:
    """The scene commands (set_object, set_transform, set_property, set_animation, ...)."""
    return [_Reader(base64.b64decode(blob)).read() for blob in _BLOB.findall(html)]


def objects(html: str) -> dict[str, dict]:
    """path -> the set_object command's object (the last one per path)."""
    return {c["path"]: c["object"] for c in commands(html) if c.get("type") == "set_object"}


def transforms(html: str) -> dict[str, np.ndarray]:
    """path -> the last 4x4 transform set on it (three.js column-major matrix)."""
    return {c["path"]: np.array(c["matrix"], float).reshape(4, 4).T
            for c in commands(html) if c.get("type") == "set_transform"}


def float32_arrays(obj) -> list[np.ndarray]:
    """All Float32Array payloads (msgpack ext type 0x17) inside a set_object's object."""
    out = []

    def walk(x):
        if isinstance(x, tuple) and len(x) == 3 and x[0] == "ext" and x[1] == 0x17:
            out.append(np.frombuffer(x[2], "<f4"))
        elif isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)

    walk(obj)
    return out
