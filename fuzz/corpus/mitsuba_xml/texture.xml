<scene version="0.6.0">
<sensor type="thinlens"><string name="focalLength" value="35mm"/><film type="hdrfilm"><integer name="cropOffsetX" value="2"/></film></sensor>
<emitter type="constant"/>
<texture type="checkerboard" id="c"><rgb name="color0" value="1"/><transform name="to_uv"><scale x="4" y="4"/></transform></texture>
<shape type="rectangle"><bsdf type="diffuse"><ref name="reflectance" id="c"/></bsdf></shape>
<shape type="rectangle"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="t.png"/></texture></bsdf></shape>
</scene>
