<scene version="3.0.0">
<default name="spp" value="4"/>
<default name="res" value="16"/>
<integrator type="path"><integer name="max_depth" value="6"/></integrator>
<sensor type="perspective"><float name="fov" value="45"/><string name="fov_axis" value="smaller"/>
<transform name="to_world"><lookat origin="0, 0, -5" target="0, 0, 0" up="0, 1, 0"/></transform>
<sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
<film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/><rfilter type="gaussian"/></film></sensor>
<bsdf type="diffuse" id="white"><spectrum name="reflectance" value="400:0.343, 500:0.747, 600:0.74, 700:0.737"/></bsdf>
<bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.57, 0.043, 0.044"/></bsdf>
<shape type="rectangle"><transform name="to_world"><scale value="2"/><rotate x="1" angle="90"/><translate y="-1"/></transform><ref id="white"/></shape>
<shape type="rectangle"><transform name="to_world"><rotate y="1" angle="90"/><translate x="-1"/></transform><ref id="red"/></shape>
<shape type="rectangle"><transform name="to_world"><scale value="0.3"/><rotate x="1" angle="90"/><translate y="0.99"/></transform>
<bsdf type="diffuse"><rgb name="reflectance" value="0.78"/></bsdf>
<emitter type="area"><spectrum name="radiance" value="400:0, 500:8, 600:15.6, 700:18.4"/></emitter></shape>
</scene>
