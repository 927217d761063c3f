#!/usr/bin/env python3
"""Writes irrgrad's glTF test scene and its pbrt twin (procedural: no external meshes).

    python3 -m venv venv && venv/bin/pip install pygltflib numpy pillow
    venv/bin/python scenes/gltf/make_scene.py            # writes into scenes/gltf/

Files written beside this script:
  checker.png     8x8-square checker texture, 64x64 sRGB
  scene.bin       the geometry (shared by scene.gltf and diffuse.gltf)
  scene.gltf      the full scene: textured diffuse floor, a gold metal sphere, a red rough plastic
                  sphere, two instances of one blue plastic box under a rotated parent node, an
                  emissive panel (KHR_materials_emissive_strength), point, spot and directional
                  lights (KHR_lights_punctual), two cameras ("Main" by matrix, "Top" by TRS)
  scene.glb       the same scene as one binary file (the texture embedded in the BIN chunk)
  diffuse.gltf    the same geometry, cameras and lights with every material Lambertian
                  (KHR_materials_specular specularFactor 0) and a hard-edged spot
  diffuse.pbrt    diffuse.gltf written as pbrt-v3 text, for tests/gltf.rs's render comparison

irrgrad's conventions used to write the pbrt twin (docs/gltf-format.md): glTF uv (u, v) is
irrgrad's (u, 1 - v); a glTF camera's matrix M gives irrgrad's camera-to-world [X, Y, -Z, t] of
M (pbrt's CTM at Camera is its inverse); candela / lux / nits are taken as irrgrad's numbers.

Licence: the same as the irrgrad project (MIT OR Apache-2.0); the scene is the project's own work.
"""
import io
import math
import os

import numpy as np
import pygltflib as g
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))
F32 = np.float32


# ---------------------------------------------------------------- geometry (numpy, float32)

def quad(corner, e1, e2, uv_scale=1.0):
    """Parallelogram corner, corner+e1, corner+e1+e2, corner+e2; front face e1 x e2 (CCW)."""
    c, a, b = (np.array(v, dtype=F32) for v in (corner, e1, e2))
    pos = np.array([c, c + a, c + a + b, c + b], dtype=F32)
    n = np.cross(a, b)
    n = n / np.linalg.norm(n)
    nrm = np.tile(n, (4, 1)).astype(F32)
    # glTF texture space: (0, 0) at the image's top-left, v down.
    uv = (np.array([[0, 1], [1, 1], [1, 0], [0, 0]], dtype=F32) * uv_scale).astype(F32)
    idx = np.array([0, 1, 2, 0, 2, 3], dtype=np.uint16)
    return pos, nrm, uv, idx


def box():
    """Unit cube [-0.5, 0.5]^3, 24 vertices (flat faces), outward CCW faces."""
    parts = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3, dtype=F32)
            n[axis] = sign
            a = np.zeros(3, dtype=F32)
            a[(axis + 1) % 3] = 1.0
            b = np.cross(n, a).astype(F32)  # a x b = n
            parts.append(quad(0.5 * n - 0.5 * a - 0.5 * b, a, b))
    return merge(parts)


def merge(parts):
    pos, nrm, uv, idx = [], [], [], []
    base = 0
    for p, n, t, i in parts:
        pos.append(p)
        nrm.append(n)
        uv.append(t)
        idx.append(i + base)
        base += len(p)
    return (np.concatenate(pos).astype(F32), np.concatenate(nrm).astype(F32), np.concatenate(uv).astype(F32),
            np.concatenate(idx).astype(np.uint16))


def sphere(segments=24, rings=12):
    """Unit UV sphere; seams duplicated so uv is continuous; faces turned outward."""
    pos, uv = [], []
    for j in range(rings + 1):
        theta = math.pi * j / rings
        for i in range(segments + 1):
            phi = 2 * math.pi * i / segments
            pos.append([math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi)])
            uv.append([i / segments, j / rings])
    pos = np.array(pos, dtype=F32)
    idx = []
    w = segments + 1
    for j in range(rings):
        for i in range(segments):
            a, b, c, d = j * w + i, j * w + i + 1, (j + 1) * w + i + 1, (j + 1) * w + i
            for t in ((a, b, c), (a, c, d)):
                p0, p1, p2 = pos[list(t)]
                cr = np.cross(p1 - p0, p2 - p0)
                if np.linalg.norm(cr) < 1e-9:
                    continue  # a pole's degenerate triangle
                idx.append(t if np.dot(cr, p0 + p1 + p2) > 0 else (t[0], t[2], t[1]))
    nrm = (pos / np.linalg.norm(pos, axis=1, keepdims=True)).astype(F32)
    return pos, nrm, np.array(uv, dtype=F32), np.array(idx, dtype=np.uint16).reshape(-1)


# ---------------------------------------------------------------- transforms

def translate(t):
    m = np.eye(4)
    m[:3, 3] = t
    return m


def scale(s):
    return np.diag([s[0], s[1], s[2], 1.0])


def quat_matrix(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w), 0],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w), 0],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y), 0],
        [0, 0, 0, 1]])


def axis_quat(axis, radians):
    axis = np.array(axis, dtype=float) / np.linalg.norm(axis)
    s = math.sin(radians / 2)
    return [float(axis[0] * s), float(axis[1] * s), float(axis[2] * s), math.cos(radians / 2)]


def matrix_quat(m):
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    t = m[0, 0] + m[1, 1] + m[2, 2]
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        return [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    i = int(np.argmax([m[0, 0], m[1, 1], m[2, 2]]))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k]) * 2
    q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
    q[i] = 0.25 * s
    q[j] = (m[j, i] + m[i, j]) / s
    q[k] = (m[k, i] + m[i, k]) / s
    return q


def look_rotation(forward, up=(0.0, 1.0, 0.0)):
    """Rotation whose -Z is `forward` and whose +Y leans towards `up` (glTF's camera/light axes)."""
    f = np.array(forward, dtype=float)
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = r, u, -f
    return m


def trs(node):
    m = np.eye(4)
    if node.get("matrix") is not None:
        return np.array(node["matrix"], dtype=float).reshape(4, 4).T
    t = node.get("translation") or [0, 0, 0]
    r = node.get("rotation") or [0, 0, 0, 1]
    s = node.get("scale") or [1, 1, 1]
    return translate(t) @ quat_matrix(r) @ scale(s) @ m


# ---------------------------------------------------------------- the scene as plain data

CHECKER_SIZE, CHECKS = 64, 8


def checker_png():
    a, b = (217, 214, 199), (60, 74, 92)
    img = Image.new("RGB", (CHECKER_SIZE, CHECKER_SIZE))
    px = img.load()
    cell = CHECKER_SIZE // CHECKS
    for y in range(CHECKER_SIZE):
        for x in range(CHECKER_SIZE):
            px[x, y] = a if ((x // cell) + (y // cell)) % 2 == 0 else b
    out = io.BytesIO()
    img.save(out, format="PNG", optimize=True)
    return out.getvalue()


EYE, TARGET = np.array([0.0, 2.2, 6.5]), np.array([0.0, 0.6, 0.0])
MAIN_CAMERA = translate(EYE) @ look_rotation(TARGET - EYE)
SPOT_POS, SPOT_AT = np.array([-2.5, 3.5, 2.0]), np.array([-0.5, 0.0, 0.0])
SUN_DIR = np.array([-0.3, -1.0, -0.5])

MATERIALS = [
    # name, base colour, metallic, roughness, textured, emissive (factor, strength)
    ("Checker floor", [1.0, 1.0, 1.0], 0.0, 1.0, True, None, "diffuse"),
    ("Gold", [1.0, 0.78, 0.34], 1.0, 0.3, False, None, "metal"),
    ("Red plastic", [0.8, 0.08, 0.06], 0.0, 0.5, False, None, "plastic"),
    ("Blue plastic", [0.1, 0.25, 0.8], 0.0, 0.35, False, None, "plastic"),
    ("Lamp", [0.8, 0.8, 0.8], 0.0, 1.0, False, ([1.0, 0.9, 0.75], 12.0), "diffuse"),
]

# name, mesh, translation, rotation (quaternion), scale, children; or matrix.
NODES = [
    {"name": "Floor", "mesh": 0},
    {"name": "Gold sphere", "mesh": 1, "translation": [1.4, 0.6, 0.2], "scale": [0.6, 0.6, 0.6]},
    {"name": "Red sphere", "mesh": 2, "translation": [0.1, 0.45, 1.3], "scale": [0.45, 0.45, 0.45]},
    {"name": "Boxes", "translation": [-1.2, 0.0, -0.5], "rotation": axis_quat([0, 1, 0], math.radians(30)),
     "children": [4, 5]},
    {"name": "Box A", "mesh": 3, "translation": [0.0, 0.35, 0.0], "scale": [0.7, 0.7, 0.7]},
    {"name": "Box B", "mesh": 3, "translation": [1.0, 0.25, 0.8], "rotation": axis_quat([0, 1, 0], math.radians(45)),
     "scale": [0.5, 0.5, 0.5]},
    {"name": "Lamp panel", "mesh": 4},
    {"name": "Main camera node", "camera": 0, "matrix": [float(x) for x in MAIN_CAMERA.T.reshape(-1)]},
    {"name": "Top camera node", "camera": 1, "translation": [0.0, 7.0, 0.0],
     "rotation": axis_quat([1, 0, 0], -math.pi / 2)},
    {"name": "Warm point", "light": 0, "translation": [2.5, 3.0, 2.0]},
    {"name": "Spot", "light": 1, "translation": [float(x) for x in SPOT_POS],
     "rotation": matrix_quat(look_rotation(SPOT_AT - SPOT_POS, up=(0, 0, -1)))},
    {"name": "Sun", "light": 2, "rotation": matrix_quat(look_rotation(SUN_DIR, up=(0, 0, -1)))},
]

CAMERAS = [("Main", 0.7, 4.0 / 3.0), ("Top", 0.9, 1.0)]


def lights(hard_spot):
    inner = 0.4499 if hard_spot else 0.25
    return [
        {"name": "Warm point", "type": "point", "color": [1.0, 0.85, 0.7], "intensity": 25.0},
        {"name": "Spot", "type": "spot", "color": [0.7, 0.8, 1.0], "intensity": 60.0,
         "spot": {"innerConeAngle": inner, "outerConeAngle": 0.45}},
        {"name": "Sun", "type": "directional", "color": [1.0, 1.0, 0.95], "intensity": 1.5},
    ]


# ---------------------------------------------------------------- glTF writing (pygltflib)

class Blob:
    """One binary buffer with 4-byte aligned buffer views."""

    def __init__(self):
        self.data = bytearray()
        self.views = []

    def add(self, raw, target=None):
        while len(self.data) % 4:
            self.data.append(0)
        self.views.append(g.BufferView(buffer=0, byteOffset=len(self.data), byteLength=len(raw), target=target))
        self.data.extend(raw)
        return len(self.views) - 1


def build(diffuse, embed_image):
    blob = Blob()
    accessors = []

    def accessor(array, kind, target, minmax=False):
        view = blob.add(array.tobytes(), target)
        comp = g.UNSIGNED_SHORT if array.dtype == np.uint16 else g.FLOAT
        a = g.Accessor(bufferView=view, componentType=comp, count=len(array), type=kind)
        if minmax:
            a.min = [float(x) for x in array.min(axis=0)]
            a.max = [float(x) for x in array.max(axis=0)]
        accessors.append(a)
        return len(accessors) - 1

    def mesh_data(pos, nrm, uv, idx):
        return {
            "POSITION": accessor(pos, g.VEC3, g.ARRAY_BUFFER, True),
            "NORMAL": accessor(nrm, g.VEC3, g.ARRAY_BUFFER),
            "TEXCOORD_0": accessor(uv, g.VEC2, g.ARRAY_BUFFER),
            "indices": accessor(idx, g.SCALAR, g.ELEMENT_ARRAY_BUFFER),
        }

    floor = mesh_data(*quad([-4, 0, 4], [8, 0, 0], [0, 0, -8], uv_scale=4.0))
    ball = mesh_data(*sphere())
    cube = mesh_data(*box())
    # The panel faces down: e1 x e2 = -Y.
    panel = mesh_data(*quad([-0.6, 2.8, 0.0], [1.2, 0, 0], [0, 0, 0.6]))

    def mesh(name, data, material):
        attrs = g.Attributes(POSITION=data["POSITION"], NORMAL=data["NORMAL"], TEXCOORD_0=data["TEXCOORD_0"])
        return g.Mesh(name=name, primitives=[g.Primitive(attributes=attrs, indices=data["indices"], material=material)])

    meshes = [mesh("Floor", floor, 0), mesh("Gold sphere", ball, 1), mesh("Red sphere", ball, 2),
              mesh("Box", cube, 3), mesh("Lamp panel", panel, 4)]

    png = checker_png()
    if embed_image:
        image = g.Image(name="checker", bufferView=blob.add(png), mimeType="image/png")
    else:
        image = g.Image(name="checker", uri="checker.png")

    materials = []
    for name, colour, metal, rough, textured, emissive, kind in MATERIALS:
        pbr = g.PbrMetallicRoughness(baseColorFactor=colour + [1.0], metallicFactor=0.0 if diffuse else metal,
                                     roughnessFactor=rough)
        if textured:
            pbr.baseColorTexture = g.TextureInfo(index=0)
        m = g.Material(name=name, pbrMetallicRoughness=pbr, extensions={})
        if diffuse or kind == "diffuse":
            m.extensions["KHR_materials_specular"] = {"specularFactor": 0.0}
        if emissive:
            m.emissiveFactor = emissive[0]
            m.extensions["KHR_materials_emissive_strength"] = {"emissiveStrength": emissive[1]}
        materials.append(m)

    nodes = []
    for n in NODES:
        node = g.Node(name=n["name"])
        for key in ("mesh", "camera", "translation", "rotation", "scale", "children", "matrix"):
            if key in n:
                setattr(node, key, n[key])
        if "light" in n:
            node.extensions = {"KHR_lights_punctual": {"light": n["light"]}}
        nodes.append(node)

    cameras = [g.Camera(name=name, type="perspective",
                        perspective=g.Perspective(yfov=yfov, aspectRatio=aspect, znear=0.05, zfar=100.0))
               for name, yfov, aspect in CAMERAS]

    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="irrgrad scenes/gltf/make_scene.py"),
        scene=0,
        scenes=[g.Scene(name="Test scene", nodes=[0, 1, 2, 3, 6, 7, 8, 9, 10, 11])],
        nodes=nodes, meshes=meshes, materials=materials, cameras=cameras,
        textures=[g.Texture(source=0, sampler=0)], images=[image],
        samplers=[g.Sampler(magFilter=g.LINEAR, minFilter=g.LINEAR_MIPMAP_LINEAR, wrapS=g.REPEAT, wrapT=g.REPEAT)],
        accessors=accessors, bufferViews=blob.views,
        buffers=[g.Buffer(byteLength=len(blob.data))],
        extensionsUsed=["KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_specular"],
        extensions={"KHR_lights_punctual": {"lights": lights(hard_spot=diffuse)}},
    )
    return gltf, bytes(blob.data), png


# ---------------------------------------------------------------- pbrt twin of diffuse.gltf

def num(x):
    return np.format_float_positional(F32(x), unique=True, trim="-")


def nums(values):
    return " ".join(num(v) for v in values)


def pbrt_mesh(data, world, out):
    pos, nrm, uv, idx = data
    uv = np.column_stack([uv[:, 0], 1.0 - uv[:, 1]])  # glTF's v runs down, irrgrad's up
    out.append("  ConcatTransform [ %s ]" % " ".join(repr(float(x)) for x in world.T.reshape(-1)))
    out.append('  Shape "trianglemesh" "integer indices" [ %s ]' % " ".join(str(int(i)) for i in idx))
    out.append('    "point P" [ %s ]' % nums(pos.reshape(-1)))
    out.append('    "normal N" [ %s ]' % nums(nrm.reshape(-1)))
    out.append('    "point2 uv" [ %s ]' % nums(uv.reshape(-1)))


def pbrt_scene():
    geometry = {
        0: quad([-4, 0, 4], [8, 0, 0], [0, 0, -8], uv_scale=4.0),
        1: sphere(), 2: sphere(), 3: box(),
        4: quad([-0.6, 2.8, 0.0], [1.2, 0, 0], [0, 0, 0.6]),
    }
    mesh_material = {0: 0, 1: 1, 2: 2, 3: 3, 4: 4}
    cam = np.linalg.inv(MAIN_CAMERA @ np.diag([1.0, 1.0, -1.0, 1.0]))  # camera_from_world, irrgrad's axes
    out = [
        "# diffuse.gltf as pbrt-v3 text, written by make_scene.py (see its docstring for the conventions).",
        "Transform [ %s ]" % " ".join(repr(float(x)) for x in cam.T.reshape(-1)),
        'Camera "perspective" "float fov" [ %s ]' % repr(math.degrees(CAMERAS[0][1])),
        'Film "image" "integer xresolution" [ 640 ] "integer yresolution" [ 480 ]',
        "WorldBegin",
        'Texture "checker" "spectrum" "imagemap" "string filename" "checker.png"',
    ]
    for light, node in zip(lights(hard_spot=True), (NODES[9], NODES[10], NODES[11])):
        m = trs(node)
        c = np.array(light["color"]) * light["intensity"]
        pos = m[:3, 3]
        fwd = m[:3, :3] @ np.array([0.0, 0.0, -1.0])
        if light["type"] == "point":
            out.append('LightSource "point" "rgb I" [ %s ] "point from" [ %s ]' % (nums(c), nums(pos)))
        elif light["type"] == "spot":
            inner, outer = light["spot"]["innerConeAngle"], light["spot"]["outerConeAngle"]
            out.append('LightSource "spot" "rgb I" [ %s ] "point from" [ %s ] "point to" [ %s ] '
                       '"float coneangle" [ %r ] "float conedeltaangle" [ %r ]'
                       % (nums(c), nums(pos), nums(pos + fwd), math.degrees(outer), math.degrees(outer - inner)))
        else:
            out.append('LightSource "distant" "rgb L" [ %s ] "point from" [ 0 0 0 ] "point to" [ %s ]'
                       % (nums(c), nums(fwd)))

    def material(i):
        name, colour, _, _, textured, emissive, _ = MATERIALS[i]
        lines = []
        if emissive:
            lines.append('  AreaLightSource "diffuse" "rgb L" [ %s ]' % nums(np.array(emissive[0]) * emissive[1]))
        if textured:
            lines.append('  Material "matte" "texture Kd" "checker"')
        else:
            lines.append('  Material "matte" "rgb Kd" [ %s ]' % nums(colour))
        return lines

    def world_of(i, parent=np.eye(4)):
        return parent @ trs(NODES[i])

    # The box mesh as an object, instanced twice (as diffuse.gltf's two box nodes are).
    out.append('ObjectBegin "box"')
    out += material(3)
    pbrt_mesh(geometry[3], np.eye(4), out)
    out.append("ObjectEnd")
    boxes = trs(NODES[3])
    for child in NODES[3]["children"]:
        out.append("AttributeBegin")
        out.append("  ConcatTransform [ %s ]" % " ".join(repr(float(x)) for x in world_of(child, boxes).T.reshape(-1)))
        out.append('  ObjectInstance "box"')
        out.append("AttributeEnd")
    for i in (0, 1, 2, 6):
        m = NODES[i]["mesh"]
        out.append("AttributeBegin")
        out += material(mesh_material[m])
        pbrt_mesh(geometry[m], world_of(i), out)
        out.append("AttributeEnd")
    out.append("WorldEnd")
    return "\n".join(out) + "\n"


def main():
    full, data, png = build(diffuse=False, embed_image=False)
    with open(os.path.join(HERE, "checker.png"), "wb") as f:
        f.write(png)
    with open(os.path.join(HERE, "scene.bin"), "wb") as f:
        f.write(data)
    full.buffers[0].uri = "scene.bin"
    full.save_json(os.path.join(HERE, "scene.gltf"))

    glb, glb_data, _ = build(diffuse=False, embed_image=True)
    glb.set_binary_blob(glb_data)
    glb.save_binary(os.path.join(HERE, "scene.glb"))

    diffuse, diffuse_data, _ = build(diffuse=True, embed_image=False)
    assert diffuse_data == data, "diffuse.gltf must share scene.bin"
    diffuse.buffers[0].uri = "scene.bin"
    diffuse.save_json(os.path.join(HERE, "diffuse.gltf"))

    with open(os.path.join(HERE, "diffuse.pbrt"), "w") as f:
        f.write(pbrt_scene())
    total = sum(os.path.getsize(os.path.join(HERE, n)) for n in os.listdir(HERE))
    print(f"wrote scenes/gltf/ ({total} bytes)")


if __name__ == "__main__":
    main()
