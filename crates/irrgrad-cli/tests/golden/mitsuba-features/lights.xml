<scene version="3.0.0">
  <default name="res" value="48"/><default name="spp" value="64"/>
  <integrator type="direct"/>
  <sensor type="perspective">
    <float name="fov" value="60"/><string name="fov_axis" value="y"/>
    <transform name="to_world"><lookat origin="0, 3, -5" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="32"/><rfilter type="box"/></film>
  </sensor>
  <emitter type="point"><point name="position" value="-1.5, 1.5, 0"/><rgb name="intensity" value="6, 3, 1"/></emitter>
  <emitter type="spot"><transform name="to_world"><lookat origin="1.5, 2, 0" target="1.5, 0, 0.5" up="0, 0, 1"/></transform>
    <rgb name="intensity" value="2, 4, 8"/><float name="cutoff_angle" value="35"/></emitter>
  <emitter type="directional"><vector name="direction" value="-1, -1, 1"/><rgb name="irradiance" value="0.3"/></emitter>
  <shape type="rectangle"><transform name="to_world"><scale value="4"/><rotate x="1" angle="-90"/></transform>
    <bsdf type="diffuse"><texture type="checkerboard" name="reflectance"><transform name="to_uv"><scale value="3"/></transform></texture></bsdf></shape>
  <shape type="cube"><transform name="to_world"><scale value="0.5"/><rotate y="1" angle="30"/><translate y="0.5"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.5, 0.7"/></bsdf></shape>
  <shape type="cylinder"><point name="p0" value="-2, 0, 1"/><point name="p1" value="-2, 1.5, 1"/><float name="radius" value="0.3"/></shape>
  <shape type="disk"><transform name="to_world"><scale value="0.4"/><rotate x="1" angle="-90"/><translate x="2" y="0.01" z="-1"/></transform><bsdf type="diffuse"><rgb name="reflectance" value="0.9, 0.9, 0.1"/></bsdf></shape>
</scene>
