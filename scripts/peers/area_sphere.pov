// POV-Ray 3.7 translation of distray's scenes/area_sphere.toml + cameras/area_sphere.toml, for
// scripts/bench-povray.sh: a huge glass sphere under an 8 x 8 area light sampled 32 x 32 = 1024
// times per diffuse shading point, between two facing mirrors, Whitted-style, max depth 24.
//
//   povray +Iscripts/peers/area_sphere.pov +Oout.hdr +FH +W1536 +H1152 -A +WT2 -D +Q9
//
// The benchmark renders at 6x the resolution with anti-aliasing off and box-filters 6 x 6 down
// to 256x192: 36 camera rays per output pixel, as distray's 6 x 6 stratified 36 spp.
//
// Conventions. distray's scene is right-handed (x right, y up, camera looking down -z); POV-Ray
// is left-handed. The coordinates are kept as they are and the camera is made right-handed with
// `right -x*aspect`: after look_at the image's right is +x, as in distray (checked by rendering
// both: the red ball, at +x, is on the right in both images).
// A distray quad is corner + a*edge_u + b*edge_v, a, b in [0, 1]; here each is a 4-point polygon
// (two-sided, like distray's opaque materials).
//
// Light. distray: quad corner (-4, 7.5, -5), edges (8,0,0), (0,0,8), facing down (edge_u x
// edge_v = -y), radiance L = (2.2, 2.1, 1.9), one-sided, 32 x 32 jittered strata, and a diffuse
// point receives albedo/pi * (A/N) sum_i L cos_p cos_l / r^2.
// Here: one light_source at the quad's centre with
//  - area_light <7.75,0,0>, <0,0,7.75>, 32, 32: POV-Ray puts its 32 grid points from -axis/2
//    to +axis/2, so axes of 8 * 31/32 put them on the centres of distray's 32 x 32 strata of
//    the 8 x 8 quad; `jitter` moves each by +-half a spacing, i.e. uniformly within its stratum:
//    the same jittered-stratified sampling as distray's.
//  - no `adaptive` keyword: POV-Ray's default Adaptive_Level is 100 (source: LightSource's
//    constructor), and TraceAreaLightSubsetShadowRay subdivides while level < Adaptive_Level,
//    so all 32 x 32 = 1024 shadow rays are traced at every diffuse point. (`adaptive N` would
//    subdivide only where corner samples differ, tracing far fewer.) 32 is a power of two, so
//    the recursive halving weights every grid point equally.
//  - area_illumination on: diffuse shading is evaluated per grid point (its own direction,
//    cosine and fall-off), not once from the light's centre.
//  - spotlight, point_at straight down, tightness 1, radius 90, falloff 90: POV-Ray's spotlight
//    attenuation is cos(theta)^tightness between the light's axis and the direction to the
//    point, with no cut-off within 90 degrees: the Lambertian emitter's cos_l, per grid point,
//    and nothing above the light's plane, like distray's one-sided quad.
//  - fade_distance 0.1, fade_power 2: POV-Ray's fall-off is 2 / (1 + (r / 0.1)^2), within 0.2%
//    of 2 * 0.01 / r^2 beyond r = 2 (nothing diffuse is within 3 of the light).
//  - colour = L * A / (2 pi 0.01): so (colour / N) * cos_p * cos_l * 2 * 0.01 / r^2 per grid point
//    is distray's albedo/pi * L * (A / N) * cos_p cos_l / r^2 exactly (POV-Ray's diffuse has no
//    1/pi). Measured at 256x192 (scripts/bench-povray.sh prints it): where the whole light is
//    visible (back wall, mirrors' walls) the two images agree within 1-2%; the floor near the
//    sphere, in its penumbra, is 13-18% darker in POV-Ray, and the whole image's mean linear
//    brightness is 0.94 of distray's. That is POV-Ray's estimator, not the light's strength:
//    with area_illumination it multiplies the fraction of visible grid points by the
//    unshadowed average of the per-point shading (ComputeFullAreaDiffuseLight, with separately
//    jittered points), while distray sums visibility * shading per sample. Near the sphere the
//    hidden points are the far, weak ones, and a numeric check of both estimators on the
//    floor predicts 0.79-0.94 there, as measured. No POV-Ray light setting removes it (without
//    area_illumination the shading is taken from the light's centre only, which is worse).
// The emitting quad itself (what rays through the glass can see) is a separate polygon with
// `emission` = L and no_shadow; distray's lamp is black from above, this one emits both ways,
// but nothing looks at it from above.
//
// Materials. diffuse albedo -> pigment + diffuse 1, ambient 0, no specular/phong (the #default
// finish); mirror 0.9 -> reflection 0.9, no diffuse; dielectric ior 1.5 -> rgbf 1, ior 1.5,
// Fresnel reflection with conserve_energy (transmission 1 - F), no diffuse.
// Shadows through glass: distray's shadow rays are blocked by any surface, the glass included;
// POV-Ray lets shadow rays through filtering objects (rgbf 1 = unfiltered), which would light
// the floor under the sphere. So the glass is `no_shadow` and an opaque sphere of radius 2.199
// inside it, `no_image no_reflection`, casts the shadow: it is invisible to camera, refracted
// and reflected rays (POV-Ray's IsImageRay / IsReflectionRay) but stops shadow rays, so POV-Ray
// traces one opaque intersection per blocked shadow ray, as distray does.
//
// Floor checker. distray's checker on the floor quad (corner (-7,0,6), edges (14,0,0), (0,0,-14),
// scale 7) has 2 x 2 squares, with parity floor((x+7)/2) + floor((6-z)/2), even -> `even`.
// POV-Ray's checker is in world space with parity floor(x)+floor(y)+floor(z), even -> first
// colour; scale 2 translate <-7, 1, 6> gives floor((x+7)/2) + floor(-1/2) + floor((z-6)/2) at
// y = 0, of the same parity (floor(-t) = -floor(t) - 1 off the square edges), and keeps y away
// from a pattern boundary.
//
// Depth. distray: max_depth 24 ray segments, branches with weight <= 1e-3 dropped;
// here max_trace_level 24 and adc_bailout 0.001. No radiosity, no ambient, no photons.

#version 3.7;

global_settings {
  assumed_gamma 1.0
  max_trace_level 24
  adc_bailout 0.001
  ambient_light rgb 0
}

#default { finish { ambient 0 diffuse 1 specular 0 phong 0 } }

background { rgb 0 }

camera {
  perspective
  location <0, 2.6, 11>
  up y
  right -x * image_width / image_height
  sky y
  angle 48            // full horizontal field of view (distray fov_axis = "x")
  look_at <0, 2.0, -2>
}

#declare Radiance = <2.2, 2.1, 1.9>;
#declare LampArea = 64;
#declare FadeD = 0.1;

light_source {
  <0, 7.5, -1>
  colour rgb Radiance * LampArea / (2 * pi * FadeD * FadeD)
  spotlight
  point_at <0, 0, -1>
  radius 90
  falloff 90
  tightness 1
  area_light <7.75, 0, 0>, <0, 0, 7.75>, 32, 32
  jitter
  area_illumination on
  fade_distance FadeD
  fade_power 2
}

// The lamp's emitting face, seen through the glass.
polygon {
  5, <-4, 7.5, -5>, <4, 7.5, -5>, <4, 7.5, 3>, <-4, 7.5, 3>, <-4, 7.5, -5>
  pigment { rgb Radiance }
  finish { emission 1 diffuse 0 }
  no_shadow
}

#declare Mirror = texture { pigment { rgb 0 } finish { diffuse 0 reflection 0.9 } }
#macro Diffuse(C) texture { pigment { rgb C } } #end

// floor: corner (-7,0,6), edges (14,0,0), (0,0,-14)
polygon {
  5, <-7, 0, 6>, <7, 0, 6>, <7, 0, -8>, <-7, 0, -8>, <-7, 0, 6>
  texture {
    pigment {
      checker colour rgb <0.75, 0.75, 0.72>, colour rgb <0.18, 0.2, 0.25>
      scale 2
      translate <-7, 1, 6>
    }
  }
}

// back wall: corner (-5,0,-8), edges (10,0,0), (0,8,0)
polygon {
  5, <-5, 0, -8>, <5, 0, -8>, <5, 8, -8>, <-5, 8, -8>, <-5, 0, -8>
  Diffuse(<0.6, 0.6, 0.6>)
}

// left mirror: corner (-5,0,6), edges (0,0,-14), (0,6,0)
polygon {
  5, <-5, 0, 6>, <-5, 0, -8>, <-5, 6, -8>, <-5, 6, 6>, <-5, 0, 6>
  texture { Mirror }
}

// right mirror: corner (5,0,-8), edges (0,0,14), (0,6,0)
polygon {
  5, <5, 0, -8>, <5, 0, 6>, <5, 6, 6>, <5, 6, -8>, <5, 0, -8>
  texture { Mirror }
}

// glass sphere
sphere {
  <0, 2.2, -1>, 2.2
  texture {
    pigment { rgbf 1 }
    finish { diffuse 0 reflection { 0, 1 fresnel on } conserve_energy }
  }
  interior { ior 1.5 }
  no_shadow
}

// its shadow (see the header)
sphere {
  <0, 2.2, -1>, 2.199
  texture { pigment { rgb 0 } finish { diffuse 0 } }
  no_image
  no_reflection
}

sphere { <2.6, 0.7, -5>, 0.7 Diffuse(<0.7, 0.12, 0.08>) }   // red ball
sphere { <-2.8, 0.9, -4.2>, 0.9 Diffuse(<0.1, 0.2, 0.65>) } // blue ball
