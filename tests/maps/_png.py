"""A minimal PNG reader for the tests (8/16-bit grey, RGB, RGBA; non-interlaced; no library).

Only what the real data in ``shared_data / "rgbd"`` needs: the TUM frame is a 16-bit grey depth
PNG and an 8-bit RGB colour PNG. Filters 0-4 are decoded; Sub and Up rows are vectorised, Average
and Paeth rows fall back to a per-byte loop (these test images use Sub only).
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

_CHANNELS = {0: 1, 2: 3, 4: 2, 6: 4}


def _paeth(a: int, b: int, c: int) -> int:
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    if pa <= pb and pa <= pc:
        return a
    return b if pb <= pc else c


def _unfilter(raw: bytes, height: int, stride: int, bpp: int) -> np.ndarray:
    data = np.frombuffer(raw, dtype=np.uint8).reshape(height, stride + 1)
    out = np.zeros((height, stride), dtype=np.uint8)
    prev = np.zeros(stride, dtype=np.uint8)
    for r in range(height):
        kind = int(data[r, 0])
        line = data[r, 1:]
        if kind == 0:
            row = line.copy()
        elif kind == 1:
            pad = (-stride) % bpp
            ext = np.concatenate([line, np.zeros(pad, np.uint8)]).reshape(-1, bpp)
            row = (np.cumsum(ext.astype(np.int64), axis=0) % 256).astype(np.uint8).ravel()[:stride]
        elif kind == 2:
            row = line + prev
        elif kind in (3, 4):
            cur = bytearray(stride)
            up = prev.tolist()
            for i, x in enumerate(line.tolist()):
                left = cur[i - bpp] if i >= bpp else 0
                if kind == 3:
                    pred = (left + up[i]) // 2
                else:
                    pred = _paeth(left, up[i], up[i - bpp] if i >= bpp else 0)
                cur[i] = (x + pred) & 0xFF
            row = np.frombuffer(bytes(cur), dtype=np.uint8)
        else:
            raise ValueError(f"unknown PNG filter type {kind} in row {r}")
        out[r] = row
        prev = row
    return out


def read_png(path: str | Path) -> np.ndarray:
    """Read a PNG into an array: (H, W) for grey, (H, W, C) otherwise; uint8 or uint16."""
    blob = Path(path).read_bytes()
    if blob[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path} is not a PNG file")
    pos, idat = 8, []
    width = height = depth = colour = 0
    while pos < len(blob):
        (length,) = struct.unpack(">I", blob[pos : pos + 4])
        kind = blob[pos + 4 : pos + 8]
        body = blob[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if interlace or depth not in (8, 16) or colour not in _CHANNELS:
                raise ValueError(f"unsupported PNG: depth {depth}, colour {colour}, {interlace=}")
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
        pos += 12 + length
    channels = _CHANNELS[colour]
    bpp = channels * depth // 8
    rows = _unfilter(zlib.decompress(b"".join(idat)), height, width * bpp, bpp)
    if depth == 16:
        img = rows.view(">u2").astype(np.uint16).reshape(height, width, channels)
    else:
        img = rows.reshape(height, width, channels)
    return img[:, :, 0] if channels == 1 else img
