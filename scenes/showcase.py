#!/usr/bin/env python3
"""Writes showcase.pbrt: a room with an image-textured floor, a mirror on
the back wall, a glass sphere, a rough copper sphere, a plastic box and 26 small area lights
(a 6 x 4 grid of ceiling panels and two wall lamps). Units are metres, y up. Our own scene.
Run from scenes/: python3 showcase.py > showcase.pbrt"""

def quad(p0, p1, p2, p3):
    pts = " ".join(f"{c:g}" for p in (p0, p1, p2, p3) for c in p)
    return f'Shape "trianglemesh" "point P" [{pts}] "integer indices" [0 1 2 0 2 3]'

def box(x0, x1, y0, y1, z0, z1):
    return "\n".join([
        quad((x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)),  # top
        quad((x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0)),  # -z
        quad((x0, y0, z1), (x0, y1, z1), (x1, y1, z1), (x1, y0, z1)),  # +z
        quad((x0, y0, z0), (x0, y1, z0), (x0, y1, z1), (x0, y0, z1)),  # -x
        quad((x1, y0, z0), (x1, y0, z1), (x1, y1, z1), (x1, y1, z0)),  # +x
    ])

out = [__doc__.replace('"""', "").strip().replace("\n", "\n# ").join(["# ", ""]),
       "LookAt 0 1.25 -1.85   0 0.9 1.6   0 1 0",
       'Camera "perspective" "float fov" [62]',
       'Film "image" "integer xresolution" [480] "integer yresolution" [360] "string filename" "showcase.exr"',
       'Sampler "sobol" "integer pixelsamples" [16]',
       'Integrator "path" "integer maxdepth" [3]',
       "WorldBegin"]
W, H, D = 2.0, 2.5, 2.0
# Floor: the committed 8-bit checker PNG, tiled 5x.
out += ['Texture "tiles" "spectrum" "imagemap" "string filename" "textures/checker.png" "float uscale" [5] "float vscale" [5]',
        'Material "matte" "texture Kd" "tiles"',
        quad((-W, 0, -D), (-W, 0, D), (W, 0, D), (W, 0, -D)) + ' "float uv" [0 0  0 1  1 1  1 0]']
out += ['Material "matte" "rgb Kd" [0.75 0.75 0.72]',
        quad((-W, H, -D), (W, H, -D), (W, H, D), (-W, H, D)),   # ceiling
        quad((-W, 0, D), (-W, H, D), (W, H, D), (W, 0, D)),     # back wall
        quad((-W, 0, -D), (W, 0, -D), (W, H, -D), (-W, H, -D)),  # wall behind the camera
        'Material "matte" "rgb Kd" [0.65 0.3 0.25]',
        quad((-W, 0, -D), (-W, H, -D), (-W, H, D), (-W, 0, D)),
        'Material "matte" "rgb Kd" [0.25 0.4 0.65]',
        quad((W, 0, -D), (W, 0, D), (W, H, D), (W, H, -D))]
# A mirror on the back wall, just in front of it.
out += ['Material "mirror" "rgb Kr" [0.92 0.92 0.92]',
        quad((-1.1, 0.5, D - 0.01), (-1.1, 2.0, D - 0.01), (0.6, 2.0, D - 0.01), (0.6, 0.5, D - 0.01))]
# Glass, rough copper, a plastic box.
out += ["AttributeBegin", 'Material "glass" "float index" [1.5]', "Translate -0.55 0.42 0.7",
        'Shape "sphere" "float radius" [0.42]', "AttributeEnd",
        "AttributeBegin", 'Material "metal" "spectrum eta" "metal-Cu-eta" "spectrum k" "metal-Cu-k" "float roughness" [0.08]',
        "Translate 0.75 0.35 1.05", 'Shape "sphere" "float radius" [0.35]', "AttributeEnd",
        "AttributeBegin", 'Material "plastic" "rgb Kd" [0.15 0.45 0.2] "rgb Ks" [0.3 0.3 0.3] "float roughness" [0.05]',
        box(0.2, 0.9, 0.0, 0.45, 0.0, 0.6), "AttributeEnd"]
# 24 ceiling panels (0.14 m, slightly different tints) and two wall lamps.
for i in range(6):
    for j in range(4):
        x, z = -1.5 + 0.6 * i, -1.2 + 0.8 * j
        t = (i * 4 + j) / 23
        L = (30 + 8 * t, 29, 30 - 8 * t)
        s = 0.07
        out += ["AttributeBegin", 'AreaLightSource "diffuse" "rgb L" [%g %g %g]' % L,
                quad((x - s, H - 0.01, z - s), (x + s, H - 0.01, z - s), (x + s, H - 0.01, z + s), (x - s, H - 0.01, z + s)),
                "AttributeEnd"]
for x, L in ((-W + 0.01, (40, 24, 12)), (W - 0.01, (12, 24, 40))):
    sgn = 1 if x < 0 else -1
    p = [(x, 1.5, 0.2), (x, 1.5, 0.5), (x, 1.8, 0.5), (x, 1.8, 0.2)]
    if sgn < 0:
        p = p[::-1]
    out += ["AttributeBegin", 'AreaLightSource "diffuse" "rgb L" [%g %g %g]' % L, quad(*p), "AttributeEnd"]
out.append("WorldEnd")
print("\n".join(out))
