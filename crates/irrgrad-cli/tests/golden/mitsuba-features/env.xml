<scene version="3.0.0">
  <default name="res" value="48"/><default name="spp" value="64"/>
  <integrator type="path"><integer name="max_depth" value="3"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="70"/>
    <transform name="to_world"><lookat origin="0.5, 1, -4" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="32"/><rfilter type="box"/></film>
  </sensor>
  <emitter type="envmap"><string name="filename" value="env.exr"/>
    <transform name="to_world"><rotate y="1" angle="30"/></transform></emitter>
  <shape type="sphere"><point name="center" value="-1.1, 0, 0"/><bsdf type="diffuse"><rgb name="reflectance" value="0.7"/></bsdf></shape>
  <shape type="sphere"><point name="center" value="1.1, 0, 0"/><bsdf type="conductor"/></shape>
  <shape type="rectangle"><transform name="to_world"><scale value="0.8"/><translate x="0" y="1.6" z="0"/></transform>
    <bsdf type="twosided"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="tex.exr"/><boolean name="raw" value="true"/></texture></bsdf></bsdf></shape>
</scene>
