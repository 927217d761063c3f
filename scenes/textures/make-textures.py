#!/usr/bin/env python3
"""Writes the example textures of scenes/textured-floor.pbrt (Python standard library only):

checker.png  64x64 8-bit sRGB: 8-texel squares of warm and cool grey with a thin dark line
             every square (high-frequency detail the irradiance cache must not blur).
sky.pfm      128x64 float lat-long map (pbrt-v3 layout: top row = light-space +z): a blue
             zenith fading to a pale horizon, dark ground below it, and a small bright sun.
"""
import math
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))


def png(path, w, h, rgb_rows):
    def chunk(kind, data):
        c = struct.pack(">I", len(data)) + kind + data
        return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    raw = b"".join(b"\x00" + bytes(row) for row in rgb_rows)
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    data += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(data)


def checker():
    rows = []
    for y in range(64):
        row = []
        for x in range(64):
            if x % 8 == 0 or y % 8 == 0:
                c = (30, 30, 34)
            elif (x // 8 + y // 8) % 2 == 0:
                c = (225, 205, 170)
            else:
                c = (110, 130, 160)
            row.extend(c)
        rows.append(row)
    png(os.path.join(HERE, "checker.png"), 64, 64, rows)


def sky():
    w, h = 128, 64
    sun = (1.1, 0.75)  # (phi, theta) in light space
    sd = (math.sin(sun[1]) * math.cos(sun[0]), math.sin(sun[1]) * math.sin(sun[0]), math.cos(sun[1]))
    out = [b"PF\n%d %d\n-1.0\n" % (w, h)]
    # PFM rows run bottom-up.
    for y in reversed(range(h)):
        theta = math.pi * (y + 0.5) / h
        for x in range(w):
            phi = 2 * math.pi * (x + 0.5) / w
            d = (math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta))
            if d[2] > 0:
                t = d[2]
                c = [0.9 - 0.6 * t, 0.95 - 0.45 * t, 1.0]
            else:
                c = [0.12, 0.1, 0.08]
            cos_sun = sum(a * b for a, b in zip(d, sd))
            if cos_sun > math.cos(math.radians(4)):
                c = [200.0, 180.0, 150.0]
            out.append(struct.pack("<3f", *c))
    with open(os.path.join(HERE, "sky.pfm"), "wb") as f:
        f.write(b"".join(out))


if __name__ == "__main__":
    checker()
    sky()
