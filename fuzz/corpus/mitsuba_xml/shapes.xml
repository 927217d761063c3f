<scene version="3.0.0">
<default name="spp" value="4"/>
<default name="res" value="16"/>
<sensor type="perspective"><float name="fov" value="45"/><string name="fov_axis" value="smaller"/>
<transform name="to_world"><lookat origin="0, 0, -5" target="0, 0, 0" up="0, 1, 0"/></transform>
<sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
<film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/><rfilter type="gaussian"/></film></sensor>
<emitter type="constant"><rgb name="radiance" value="1"/></emitter>
<shape type="cube"><bsdf type="roughconductor"><string name="material" value="Au"/><float name="alpha" value="0.2"/></bsdf></shape>
<shape type="sphere"><point name="center" x="1" y="2" z="3"/><float name="radius" value="0.5"/><bsdf type="dielectric"><string name="int_ior" value="bk7"/></bsdf></shape>
<shape type="disk"><boolean name="flip_normals" value="true"/><bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.2 0.3 0.4"/></bsdf></shape>
<shape type="cylinder"><point name="p0" value="0 0 0"/><point name="p1" value="0 1 0"/><float name="radius" value="0.2"/><bsdf type="principled"><float name="metallic" value="1"/></bsdf></shape>
<shape type="shapegroup" id="g"><shape type="cube"/><shape type="rectangle"><bsdf type="twosided"><bsdf type="diffuse"/></bsdf></shape></shape>
<shape type="instance"><ref id="g"/><transform name="to_world"><matrix value="1 0 0 5 0 1 0 0 0 0 1 0 0 0 0 1"/></transform></shape>
</scene>
