#!/usr/bin/env python3
"""Writes leaves.pbrt and textures/leaf-alpha.png: a canopy of 1,500 instanced leaf quads,
each cut out by the leaf-shaped alpha texture, over a floor and a grey sphere, in sunlight and
a blue sky: the floor shows the canopy's dappled shadow. pbrt-v4 syntax (its cut-outs keep a
hit with probability alpha; the mask is 0 or 1 but for its rim). Units are metres, y up. Our
own scene. Run from scenes/: python3 leaves.py > leaves.pbrt"""
import random, struct, zlib

def leaf_png(path, n=64):
    """A grey 8-bit PNG: 255 inside a pointed leaf (the lens between two circles), 0 outside."""
    rows = []
    for j in range(n):
        y = (j + 0.5) / n * 2 - 1          # -1 .. 1 across the leaf
        row = bytearray([0])               # PNG filter type 0
        for i in range(n):
            x = (i + 0.5) / n * 2 - 1      # -1 .. 1 along the leaf
            # Two circles of radius r whose centres sit at (0, +-d) meet at x = +-1.
            r, d = 1.25, 0.75
            inside = x * x + (y - d) ** 2 < r * r and x * x + (y + d) ** 2 < r * r
            row.append(255 if inside else 0)
        rows.append(bytes(row))
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", n, n, 8, 0, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(b"".join(rows), 9)) + chunk(b"IEND", b"")
    open(path, "wb").write(png)

leaf_png("textures/leaf-alpha.png")
rng = random.Random(7)
out = [__doc__.replace('"""', "").strip().replace("\n", "\n# ").join(["# ", ""]),
       "LookAt 0 1.0 4.8   0 1.25 0   0 1 0",
       'Camera "perspective" "float fov" [50]',
       'Film "rgb" "integer xresolution" [384] "integer yresolution" [256] "string filename" "leaves.exr"',
       'Sampler "zsobol" "integer pixelsamples" [16]',
       'Integrator "path" "integer maxdepth" [2]',
       "WorldBegin",
       'LightSource "distant" "point3 from" [1.5 4 1] "point3 to" [0 0 0] "rgb L" [2.5 2.4 2.2]',
       'LightSource "infinite" "rgb L" [0.25 0.3 0.4]',
       'Texture "leaf" "float" "imagemap" "string filename" "textures/leaf-alpha.png" "string encoding" "linear"',
       'Material "diffuse" "rgb reflectance" [0.55 0.5 0.45]',
       'Shape "trianglemesh" "point3 P" [-8 0 -8  8 0 -8  8 0 8  -8 0 8] "integer indices" [0 1 2 0 2 3]',
       'AttributeBegin',
       '  Material "diffuse" "rgb reflectance" [0.5 0.5 0.5]',
       '  Translate 0.6 0.35 0.8',
       '  Shape "sphere" "float radius" [0.35]',
       'AttributeEnd',
       'ObjectBegin "leaf"',
       '  Material "diffuse" "rgb reflectance" [0.18 0.42 0.12]',
       '  Shape "trianglemesh" "point3 P" [-0.16 0 -0.08  0.16 0 -0.08  0.16 0 0.08  -0.16 0 0.08]',
       '    "integer indices" [0 1 2 0 2 3] "point2 uv" [0 0 1 0 1 1 0 1] "texture alpha" "leaf"',
       'ObjectEnd']
for _ in range(1500):
    # A flattened dome of leaves 1.6 to 2.6 m up.
    while True:
        x, z = rng.uniform(-2.2, 2.2), rng.uniform(-2.2, 2.2)
        if x * x + z * z < 2.2 * 2.2:
            break
    y = 2.6 - 0.2 * (x * x + z * z) + rng.uniform(-0.25, 0.25)
    out += ["AttributeBegin",
            f"  Translate {x:.3f} {y:.3f} {z:.3f}",
            f"  Rotate {rng.uniform(0, 360):.1f} 0 1 0",
            f"  Rotate {rng.uniform(-40, 40):.1f} 1 0 0",
            '  ObjectInstance "leaf"',
            "AttributeEnd"]
print("\n".join(out))
