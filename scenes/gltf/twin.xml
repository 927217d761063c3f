<scene version="3.0.0">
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
    <float name="fov" value="40.10704565915762"/>
    <float name="near_clip" value="0.05"/>
    <float name="far_clip" value="100"/>
    <transform name="to_world">
      <lookat origin="0.0, 2.2, 6.5" target="0.0, 0.6, 0.0" up="0, 1, 0"/>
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
      <float name="alpha" value="0.09"/>
      <rgb name="eta" value="1, 1, 1"/>
      <rgb name="k" value="199.98999975, 3.765875487, 1.435481125"/>
    </bsdf>
  </bsdf>
  <bsdf type="twosided" id="red">
    <bsdf type="blendbsdf">
      <float name="weight" value="0.5"/>
      <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.08, 0.06"/></bsdf>
      <bsdf type="roughconductor">
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.25"/>
        <rgb name="eta" value="1.5, 1.5, 1.5"/>
        <rgb name="k" value="0, 0, 0"/>
      </bsdf>
    </bsdf>
  </bsdf>
  <bsdf type="twosided" id="blue">
    <bsdf type="diffuse"><rgb name="reflectance" value="0.1, 0.25, 0.8"/></bsdf>
  </bsdf>
  <bsdf type="twosided" id="lamp">
    <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.8, 0.8"/></bsdf>
  </bsdf>

  <emitter type="point">
    <point name="position" value="2.5, 3.0, 2.0"/>
    <rgb name="intensity" value="25.0, 21.25, 17.5"/>
  </emitter>
  <emitter type="spot">
    <transform name="to_world"><lookat origin="-2.5, 3.5, 2.0" target="-2.055555556, 2.722222222, 1.555555556" up="0, 1, 0"/></transform>
    <rgb name="intensity" value="42.0, 48.0, 60.0"/>
    <float name="cutoff_angle" value="25.783100780887047"/>
    <float name="beam_width" value="25.77737120293574"/>
  </emitter>
  <emitter type="directional">
    <vector name="direction" value="-0.259160528, -0.863868426, -0.431934213"/>
    <rgb name="irradiance" value="1.5, 1.5, 1.425"/>
  </emitter>

  <shape type="ply">
    <string name="filename" value="twin/floor.ply"/>
    <transform name="to_world"><matrix value="1.0 0.0 0.0 0.0 0.0 1.0 0.0 0.0 0.0 0.0 1.0 0.0 0.0 0.0 0.0 1.0"/></transform>
    <ref id="checker"/>
  </shape>
  <shape type="ply">
    <string name="filename" value="twin/sphere.ply"/>
    <transform name="to_world"><matrix value="0.6 0.0 0.0 1.4 0.0 0.6 0.0 0.6 0.0 0.0 0.6 0.2 0.0 0.0 0.0 1.0"/></transform>
    <ref id="gold"/>
  </shape>
  <shape type="ply">
    <string name="filename" value="twin/sphere.ply"/>
    <transform name="to_world"><matrix value="0.45 0.0 0.0 0.1 0.0 0.45 0.0 0.45 0.0 0.0 0.45 1.3 0.0 0.0 0.0 1.0"/></transform>
    <ref id="red"/>
  </shape>
  <shape type="shapegroup" id="box">
    <shape type="ply">
      <string name="filename" value="twin/box.ply"/>
      <ref id="blue"/>
    </shape>
  </shape>
  <shape type="instance">
    <ref id="box"/>
    <transform name="to_world"><matrix value="0.606217782649 0.0 0.35 -1.2 0.0 0.7 0.0 0.35 -0.35 0.0 0.606217782649 -0.5 0.0 0.0 0.0 1.0"/></transform>
  </shape>
  <shape type="instance">
    <ref id="box"/>
    <transform name="to_world"><matrix value="0.129409522551 0.0 0.482962913145 0.066025403784 0.0 0.5 0.0 0.25 -0.482962913145 0.0 0.129409522551 -0.307179676972 0.0 0.0 0.0 1.0"/></transform>
  </shape>
  <shape type="ply">
    <string name="filename" value="twin/panel.ply"/>
    <transform name="to_world"><matrix value="1.0 0.0 0.0 0.0 0.0 1.0 0.0 0.0 0.0 0.0 1.0 0.0 0.0 0.0 0.0 1.0"/></transform>
    <ref id="lamp"/>
    <emitter type="area"><rgb name="radiance" value="12.0, 10.8, 9.0"/></emitter>
  </shape>
</scene>
