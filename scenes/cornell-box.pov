// The Cornell box of scenes/cornell-box.pbrt in POV-Ray 3.7's language: the Cornell Program of
// Computer Graphics' published measurements (mm), the same reflectances, the same camera, one
// diffuse bounce by radiosity with the settings of scenes/writeup.pov. Render:
// povray +Icornell-box.pov +W512 +H512 +WT2 -A +FH.
//
// Handedness: the data is right-handed (red wall at large x, on the left as the camera looks
// along +z); POV-Ray is left-handed, so `right -x` puts +x on the left, as pbrt's `Scale -1 1 1`.
//
// Units, as in scenes/writeup.pov: with `diffuse 1` and fade_power 2 (attenuation 2 fd^2 / d^2
// at fade_distance fd = 0.01 mm), a point light of colour I / (2 pi fd^2) shades a surface of
// reflectance rho with rho/pi * I cos / d^2, the physical value. The pbrt light is a diffuse
// emitter of radiance L = (17, 12, 4) over A = 130 x 105 mm^2, facing down: its intensity is
// L A cos(theta), so the colour is L A / (2 pi fd^2) = L * 2.1725e7 and a spotlight with
// `tightness 1` (intensity times cos(theta) around `point_at`) gives the cosine. The area light is
// 2 x 2 jittered lights, pbrt-v2's `nsamples 4`; the emitter's face, for the camera only, is an
// emissive patch that radiosity rays do not see (the light is counted once).
#version 3.7;

global_settings {
  assumed_gamma 1.0
  ambient_light rgb 0
  max_trace_level 5
  radiosity {
    count 512
    error_bound 0.1
    recursion_limit 1
    pretrace_start 0.08
    pretrace_end 0.01
  }
}

// pbrt: LookAt 278 273 -800  278 273 0  0 1 0, fov 39.3077 degrees (square image).
camera {
  perspective
  location <278, 273, -800>
  sky y
  up y
  right -x
  angle 39.3077
  look_at <278, 273, 0>
}

#macro Matte(Rho)
  texture {
    pigment { rgb Rho }
    finish { ambient 0 emission 0 diffuse 1 brilliance 1 specular 0 phong 0 reflection 0 }
  }
#end

#macro Quad(A, B, C, D)
  triangle { A, B, C }
  triangle { A, C, D }
#end

// Floor, ceiling, back wall.
mesh {
  Quad(<552.8, 0, 0>, <0, 0, 0>, <0, 0, 559.2>, <549.6, 0, 559.2>)
  Quad(<556, 548.8, 0>, <556, 548.8, 559.2>, <0, 548.8, 559.2>, <0, 548.8, 0>)
  Quad(<549.6, 0, 559.2>, <0, 0, 559.2>, <0, 548.8, 559.2>, <556, 548.8, 559.2>)
  Matte(<0.725, 0.71, 0.68>)
}

// Short block.
mesh {
  Quad(<130, 165, 65>, <82, 165, 225>, <240, 165, 272>, <290, 165, 114>)
  Quad(<290, 0, 114>, <290, 165, 114>, <240, 165, 272>, <240, 0, 272>)
  Quad(<130, 0, 65>, <130, 165, 65>, <290, 165, 114>, <290, 0, 114>)
  Quad(<82, 0, 225>, <82, 165, 225>, <130, 165, 65>, <130, 0, 65>)
  Quad(<240, 0, 272>, <240, 165, 272>, <82, 165, 225>, <82, 0, 225>)
  Matte(<0.725, 0.71, 0.68>)
}

// Tall block.
mesh {
  Quad(<423, 330, 247>, <265, 330, 296>, <314, 330, 456>, <472, 330, 406>)
  Quad(<423, 0, 247>, <423, 330, 247>, <472, 330, 406>, <472, 0, 406>)
  Quad(<472, 0, 406>, <472, 330, 406>, <314, 330, 456>, <314, 0, 456>)
  Quad(<314, 0, 456>, <314, 330, 456>, <265, 330, 296>, <265, 0, 296>)
  Quad(<265, 0, 296>, <265, 330, 296>, <423, 330, 247>, <423, 0, 247>)
  Matte(<0.725, 0.71, 0.68>)
}

// Red (left) and green (right) walls.
mesh {
  Quad(<552.8, 0, 0>, <549.6, 0, 559.2>, <556, 548.8, 559.2>, <556, 548.8, 0>)
  Matte(<0.63, 0.065, 0.05>)
}
mesh {
  Quad(<0, 0, 559.2>, <0, 0, 0>, <0, 548.8, 0>, <0, 548.8, 559.2>)
  Matte(<0.14, 0.45, 0.091>)
}

// The emitter's face, 0.1 mm under the ceiling, seen by the camera only.
mesh {
  Quad(<343, 548.7, 227>, <343, 548.7, 332>, <213, 548.7, 332>, <213, 548.7, 227>)
  texture {
    pigment { rgb <17, 12, 4> }
    finish { ambient 0 emission 1 diffuse 0 specular 0 phong 0 reflection 0 }
  }
  no_shadow
  no_radiosity
}

// The area light: 130 x 105 mm centred at (278, 548.6, 279.5), 2 x 2 jittered, facing down.
light_source {
  <278, 548.6, 279.5>
  color rgb <17, 12, 4> * 2.1725e7
  spotlight
  point_at <278, 0, 279.5>
  radius 89
  falloff 90
  tightness 1
  area_light <130, 0, 0>, <0, 0, 105>, 2, 2
  jitter
  area_illumination on
  fade_distance 0.01
  fade_power 2
}
