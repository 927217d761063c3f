<scene version="3.0.0">
<default name="spp" value="4"/>
<default name="res" value="16"/>
<sensor type="perspective"><float name="fov" value="45"/><string name="fov_axis" value="smaller"/>
<transform name="to_world"><lookat origin="0, 0, -5" target="0, 0, 0" up="0, 1, 0"/></transform>
<sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
<film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/><rfilter type="gaussian"/></film></sensor>
<integrator type="irradiancecache"><float name="error" value="0.2"/><integer name="gather_rays" value="64"/></integrator>
<emitter type="point"><point name="position" value="0 2 0"/><rgb name="intensity" value="10"/></emitter>
<emitter type="spot"><transform name="to_world"><lookat origin="0 3 0" target="0 0 0" up="0 0 1"/></transform><float name="cutoff_angle" value="30"/><spectrum name="intensity" value="5"/></emitter>
<emitter type="directional"><vector name="direction" value="0 -1 0"/><spectrum name="irradiance" type="blackbody"><float name="temperature" value="5000"/></spectrum></emitter>
<shape type="rectangle"><bsdf type="blendbsdf"><float name="weight" value="0.3"/><bsdf type="diffuse"/><bsdf type="conductor"/></bsdf></shape>
<shape type="cube"><bsdf type="mask"><float name="opacity" value="0.5"/><bsdf type="bumpmap"><bsdf type="radio"/></bsdf></bsdf></shape>
<bsdf type="diffuse" id="g"/><alias id="g" as="h"/><shape type="cube"><ref id="h"/></shape>
</scene>
