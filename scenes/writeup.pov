// The write-up's test scene (scenes/writeup.pbrt) in POV-Ray 3.7's language, from the same
// published dimensions: white box x,z in [-1,1], y in [0,2] (front open), a grey sphere lit only
// indirectly, a two-sided blocker quad under a spot light. Coordinates are the pbrt scene's
// world coordinates (y up, right-handed); `right -x` makes the camera right-handed, so +x is on
// the right of the image as in pbrt. Render: povray +Iwriteup.pov +W512 +H512 +WT2 -A +FH.
//
// Units: POV-Ray's diffuse shading is pigment * diffuse * light colour * attenuation * cos,
// with no 1/pi; the physical value is rho/pi * I cos / d^2. With `diffuse 1`, pigment = rho and
// fade_power 2 (attenuation 2 / (1 + (d / fade_distance)^2) ~ 2 fd^2 / d^2, within 0.03 % for
// d >= 0.6 at fd = 0.01), the light colour is I / (2 pi fd^2) = 20 / (2 pi 1e-4) = 31831 for
// I = 20 W/sr. Radiosity multiplies the cosine-weighted mean incident radiance (E / pi) by
// pigment * diffuse, which is rho/pi * E: the same units. Output is linear (assumed_gamma 1).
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

// pbrt: LookAt 0 1 3.88  0 1 0  0 1 0, fov 39.3 degrees on the shorter axis (square image:
// both). POV-Ray's `angle` is the horizontal field of view of the `right` vector.
camera {
  perspective
  location <0, 1, 3.88>
  sky y
  up y
  right -x
  angle 39.3
  look_at <0, 1, 0>
}

#declare White = texture {
  pigment { rgb 0.75 }
  finish { ambient 0 emission 0 diffuse 1 brilliance 1 specular 0 phong 0 reflection 0 }
}
#declare Grey = texture {
  pigment { rgb 0.5 }
  finish { ambient 0 emission 0 diffuse 1 brilliance 1 specular 0 phong 0 reflection 0 }
}

// Floor (y = 0), ceiling (y = 2), back wall (z = -1), left (x = -1) and right (x = 1) walls.
#macro Quad(A, B, C, D)
  triangle { A, B, C }
  triangle { A, C, D }
#end
mesh {
  Quad(<-1, 0, -1>, <1, 0, -1>, <1, 0, 1>, <-1, 0, 1>)
  Quad(<-1, 2, -1>, <1, 2, -1>, <1, 2, 1>, <-1, 2, 1>)
  Quad(<-1, 0, -1>, <1, 0, -1>, <1, 2, -1>, <-1, 2, -1>)
  Quad(<-1, 0, -1>, <-1, 0, 1>, <-1, 2, 1>, <-1, 2, -1>)
  Quad(<1, 0, -1>, <1, 0, 1>, <1, 2, 1>, <1, 2, -1>)
  texture { White }
}

// The two-sided blocker x,z in [-0.25, 0.25] at y = 1.3: it hides the sphere from the light.
mesh {
  Quad(<-0.25, 1.3, -0.25>, <0.25, 1.3, -0.25>, <0.25, 1.3, 0.25>, <-0.25, 1.3, 0.25>)
  texture { White }
}

// The grey sphere, albedo 0.5, centre (0, 0.4, 0), radius 0.4.
sphere { <0, 0.4, 0>, 0.4 texture { Grey } }

// pbrt: spot at (0, 1.95, 0) towards (0, 0, 0), I = 20 W/sr, coneangle 45, conedeltaangle 1
// (full intensity to 44 degrees, falling off to zero at 45).
light_source {
  <0, 1.95, 0>
  color rgb 31830.989
  spotlight
  point_at <0, 0, 0>
  radius 44
  falloff 45
  tightness 0
  fade_distance 0.01
  fade_power 2
}
