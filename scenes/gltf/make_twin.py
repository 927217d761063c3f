#!/usr/bin/env python3
"""Writes twin.gltf (the test scene with materials Mitsuba 3 can express) and its Mitsuba 3 twin.

    python3 -m venv venv && venv/bin/pip install pygltflib numpy pillow
    venv/bin/python scenes/gltf/make_scene.py && venv/bin/python scenes/gltf/make_twin.py

Files written beside this script (the geometry, cameras, lights and texture are make_scene.py's):
  twin.gltf       scene.gltf (sharing scene.bin and checker.png) with two materials changed so that
                  Mitsuba's plugins mean exactly what irrgrad makes of them, and the spot's falloff
                  band narrowed to 0.0001 rad (Mitsuba's spot falls off linearly in angle, glTF's
                  by the square of a ramp in cosine; a hard edge is the same in both):
                    red sphere   base colour 0.5x (0.4, 0.04, 0.03), KHR_materials_specular
                                 specularFactor 0.5, roughness 0.5, ior 1.5 (irrgrad: plastic,
                                 Ks 0.5, GGX alpha 0.25)
                    blue boxes   Lambertian (specularFactor 0)
                  the textured floor (Lambertian), the gold metal (a conductor) and the lamp are
                  scene.gltf's.
  twin.xml        the same scene as Mitsuba 3 XML: the meshes as binary PLY in twin/ (object space,
                  placed by to_world matrices; the box as a shapegroup instanced twice), every BSDF
                  twosided (irrgrad shades both sides of a surface, Mitsuba's BSDFs are one-sided):
                    floor        diffuse, bitmap checker.png (bilinear, repeat)
                    gold         roughconductor, GGX alpha 0.09, eta 1, k = 2 sqrt(r) / sqrt(1 - r)
                                 of the base colour r (irrgrad's glTF metal, docs/gltf-format.md)
                    red          blendbsdf weight 0.5 of diffuse (0.8, 0.08, 0.06) and a
                                 roughconductor with eta 1.5, k 0, GGX alpha 0.25: the sum
                                 (0.4, 0.04, 0.03)/pi + 0.5 F(1.5) D G / (4 cos cos), which is
                                 irrgrad's plastic (a conductor of real index has the dielectric's
                                 Fresnel term; Mitsuba's reflectances may not exceed 1, hence the
                                 halved colour and coat)
                    blue, lamp   diffuse
                  point, spot and directional emitters with the glTF numbers (candela, lux), the
                  lamp's area emitter (nits), a perspective sensor with fov_axis y, near and far
                  clip of the "Main" camera, a box filter, the path integrator.
  twin/*.ply      floor, sphere (both spheres), box, lamp panel: positions, normals and uvs as in
                  scene.bin (glTF's uv and Mitsuba's both have v = 0 at the image's top row).

Mitsuba 3 reads twin.xml as it is (`mi.load_file`); tests/gltf_mitsuba.rs has the render commands.
Licence: the same as the irrgrad project (MIT OR Apache-2.0); the scene is the project's own work.
"""
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import make_scene as base  # noqa: E402

RED = [0.4, 0.04, 0.03]
RED_SPECULAR = 0.5


def twin_gltf():
    gltf, data, _ = base.build(diffuse=False, embed_image=False)
    with open(os.path.join(HERE, "scene.bin"), "rb") as f:
        assert f.read() == data, "twin.gltf shares scene.bin: run make_scene.py first"
    red, blue = gltf.materials[2], gltf.materials[3]
    assert red.name == "Red plastic" and blue.name == "Blue plastic"
    red.name = "Red coated"
    red.pbrMetallicRoughness.baseColorFactor = RED + [1.0]
    red.extensions["KHR_materials_specular"] = {"specularFactor": RED_SPECULAR}
    blue.name = "Blue matte"
    blue.extensions["KHR_materials_specular"] = {"specularFactor": 0.0}
    gltf.extensions["KHR_lights_punctual"]["lights"] = base.lights(hard_spot=True)
    gltf.asset.generator = "irrgrad scenes/gltf/make_twin.py"
    gltf.buffers[0].uri = "scene.bin"
    return gltf


def write_ply(path, pos, nrm, uv, idx):
    tris = idx.reshape(-1, 3).astype(np.int32)
    vert = np.zeros(len(pos), dtype=[("p", "<f4", 3), ("n", "<f4", 3), ("t", "<f4", 2)])
    vert["p"], vert["n"], vert["t"] = pos, nrm, uv
    face = np.zeros(len(tris), dtype=[("k", "u1"), ("i", "<i4", 3)])
    face["k"], face["i"] = 3, tris
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment irrgrad scenes/gltf/make_twin.py\n"
        f"element vertex {len(pos)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        "property float u\nproperty float v\n"
        f"element face {len(tris)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    with open(path, "wb") as f:
        f.write(header.encode())
        f.write(vert.tobytes())
        f.write(face.tobytes())


def matrix(m):
    return " ".join(repr(round(float(x), 12)) for x in m.reshape(-1))  # row by row, as Mitsuba reads it


def vec(v):
    return ", ".join(repr(round(float(x), 9)) for x in v)


def twin_xml():
    lights = base.lights(hard_spot=True)
    point, spot, sun = lights
    nodes = base.NODES
    yfov = base.CAMERAS[0][1]
    gold = np.minimum(np.array(base.MATERIALS[1][1]), 0.9999)
    k = 2.0 * np.sqrt(gold) / np.sqrt(1.0 - gold)
    lamp_colour, lamp_strength = base.MATERIALS[4][5]
    spot_pos = base.trs(nodes[10])[:3, 3]
    spot_dir = base.trs(nodes[10])[:3, :3] @ np.array([0.0, 0.0, -1.0])
    sun_dir = base.trs(nodes[11])[:3, :3] @ np.array([0.0, 0.0, -1.0])
    boxes = base.trs(nodes[3])
    shape = lambda mesh, m, bsdf, extra="": (  # noqa: E731
        f'  <shape type="ply">\n    <string name="filename" value="twin/{mesh}.ply"/>\n'
        f'    <transform name="to_world"><matrix value="{matrix(m)}"/></transform>\n'
        f'    <ref id="{bsdf}"/>{extra}\n  </shape>\n'
    )
    out = f"""<scene version="3.0.0">
  <!-- scenes/gltf/twin.gltf as Mitsuba 3 XML, written by make_twin.py (its docstring says how). -->
  <default name="spp" value="64"/>
  <default name="width" value="640"/>
  <default name="height" value="480"/>
  <default name="max_depth" value="8"/>

  <integrator type="path">
    <integer name="max_depth" value="$max_depth"/>
  </integrator>

  <sensor type="perspective">
    <string name="fov_axis" value="y"/>
    <float name="fov" value="{math.degrees(yfov)!r}"/>
    <float name="near_clip" value="0.05"/>
    <float name="far_clip" value="100"/>
    <transform name="to_world">
      <lookat origin="{vec(base.EYE)}" target="{vec(base.TARGET)}" up="0, 1, 0"/>
    </transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm">
      <integer name="width" value="$width"/>
      <integer name="height" value="$height"/>
      <rfilter type="box"/>
    </film>
  </sensor>

  <bsdf type="twosided" id="checker">
    <bsdf type="diffuse">
      <texture type="bitmap" name="reflectance">
        <string name="filename" value="checker.png"/>
        <string name="filter_type" value="bilinear"/>
        <string name="wrap_mode" value="repeat"/>
      </texture>
    </bsdf>
  </bsdf>
  <bsdf type="twosided" id="gold">
    <bsdf type="roughconductor">
      <string name="distribution" value="ggx"/>
      <float name="alpha" value="{base.MATERIALS[1][3] ** 2!r}"/>
      <rgb name="eta" value="1, 1, 1"/>
      <rgb name="k" value="{vec(k)}"/>
    </bsdf>
  </bsdf>
  <bsdf type="twosided" id="red">
    <bsdf type="blendbsdf">
      <float name="weight" value="{RED_SPECULAR!r}"/>
      <bsdf type="diffuse"><rgb name="reflectance" value="{vec(np.array(RED) / (1.0 - RED_SPECULAR))}"/></bsdf>
      <bsdf type="roughconductor">
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="{base.MATERIALS[2][3] ** 2!r}"/>
        <rgb name="eta" value="1.5, 1.5, 1.5"/>
        <rgb name="k" value="0, 0, 0"/>
      </bsdf>
    </bsdf>
  </bsdf>
  <bsdf type="twosided" id="blue">
    <bsdf type="diffuse"><rgb name="reflectance" value="{vec(base.MATERIALS[3][1])}"/></bsdf>
  </bsdf>
  <bsdf type="twosided" id="lamp">
    <bsdf type="diffuse"><rgb name="reflectance" value="{vec(base.MATERIALS[4][1])}"/></bsdf>
  </bsdf>

  <emitter type="point">
    <point name="position" value="{vec(base.trs(nodes[9])[:3, 3])}"/>
    <rgb name="intensity" value="{vec(np.array(point["color"]) * point["intensity"])}"/>
  </emitter>
  <emitter type="spot">
    <transform name="to_world"><lookat origin="{vec(spot_pos)}" target="{vec(spot_pos + spot_dir)}" up="0, 1, 0"/></transform>
    <rgb name="intensity" value="{vec(np.array(spot["color"]) * spot["intensity"])}"/>
    <float name="cutoff_angle" value="{math.degrees(spot["spot"]["outerConeAngle"])!r}"/>
    <float name="beam_width" value="{math.degrees(spot["spot"]["innerConeAngle"])!r}"/>
  </emitter>
  <emitter type="directional">
    <vector name="direction" value="{vec(sun_dir)}"/>
    <rgb name="irradiance" value="{vec(np.array(sun["color"]) * sun["intensity"])}"/>
  </emitter>

"""
    out += shape("floor", base.trs(nodes[0]), "checker")
    out += shape("sphere", base.trs(nodes[1]), "gold")
    out += shape("sphere", base.trs(nodes[2]), "red")
    out += '  <shape type="shapegroup" id="box">\n    <shape type="ply">\n'
    out += '      <string name="filename" value="twin/box.ply"/>\n      <ref id="blue"/>\n    </shape>\n  </shape>\n'
    for child in nodes[3]["children"]:
        m = boxes @ base.trs(nodes[child])
        out += f'  <shape type="instance">\n    <ref id="box"/>\n'
        out += f'    <transform name="to_world"><matrix value="{matrix(m)}"/></transform>\n  </shape>\n'
    radiance = np.array(lamp_colour) * lamp_strength
    out += shape("panel", base.trs(nodes[6]), "lamp",
                 f'\n    <emitter type="area"><rgb name="radiance" value="{vec(radiance)}"/></emitter>')
    out += "</scene>\n"
    return out


def main():
    twin_gltf().save_json(os.path.join(HERE, "twin.gltf"))
    os.makedirs(os.path.join(HERE, "twin"), exist_ok=True)
    meshes = {
        "floor": base.quad([-4, 0, 4], [8, 0, 0], [0, 0, -8], uv_scale=4.0),
        "sphere": base.sphere(),
        "box": base.box(),
        "panel": base.quad([-0.6, 2.8, 0.0], [1.2, 0, 0], [0, 0, 0.6]),
    }
    for name, data in meshes.items():
        write_ply(os.path.join(HERE, "twin", name + ".ply"), *data)
    with open(os.path.join(HERE, "twin.xml"), "w") as f:
        f.write(twin_xml())
    print("wrote scenes/gltf/twin.gltf, twin.xml and twin/*.ply")


if __name__ == "__main__":
    main()
