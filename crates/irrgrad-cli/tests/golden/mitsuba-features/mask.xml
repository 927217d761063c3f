<scene version="3.0.0">
  <default name="res" value="48"/><default name="spp" value="64"/>
  <integrator type="path"><integer name="max_depth" value="2"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/><string name="fov_axis" value="y"/>
    <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="24"/><rfilter type="box"/></film>
  </sensor>
  <!-- A glowing blue backdrop seen through two masked green quads: a checkerboard opacity
       (Mitsuba evaluates it as a scalar, with its colours the other way round) and a constant
       opacity of 0.3; a white sky lights the quads. -->
  <shape type="rectangle">
    <transform name="to_world"><scale value="6"/><translate z="-1"/></transform>
    <emitter type="area"><rgb name="radiance" value="0.1, 0.2, 1"/></emitter>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><translate x="-1.1"/></transform>
    <bsdf type="mask">
      <texture type="checkerboard" name="opacity"><float name="color0" value="0"/><float name="color1" value="1"/>
        <transform name="to_uv"><scale x="2" y="2"/></transform></texture>
      <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.7, 0.1"/></bsdf>
    </bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><translate x="1.1"/></transform>
    <bsdf type="mask"><float name="opacity" value="0.3"/>
      <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.7, 0.1"/></bsdf>
    </bsdf>
  </shape>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
</scene>
