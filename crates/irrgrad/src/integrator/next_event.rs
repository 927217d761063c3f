//! Next-event estimation: the direct light a hit reflects from the sampled lights (point,
//! spot, distant, area), one sample of every light where a scene has few, else of the lights
//! the scene's light sampler chooses ([`crate::light`]); at a camera hit an area light's
//! `nsamples` points, stratified, and where many lights compete, several chosen lights (two or
//! four: [`FOUR_LIGHTS_FROM`]).
use super::pixel_state::PixelState;
use crate::light::pixel::Receiver;
use crate::light::{Light, LightChoice, LightSample, LightSamplerKind};
use crate::world::{SurfaceHit, Tracer, World};
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::Stream;
use std::f32::consts::FRAC_1_PI;

/// Skips the pair of dimensions of a draw whose numbers are not needed (the dimension layout
/// stays that of drawing them, see [`irrgrad_math::sampler`]); the point it returns is never read.
#[inline]
pub(super) fn skip2(stream: &mut Stream) -> Vec2 {
    stream.skip(2);
    Vec2::ZERO
}

/// Radiance reflected towards the viewer by next-event estimation: ρ/π · L_i cos θ / pdf,
/// one sample of every light (scenes with few lights, or `--light-sampler all`), or of one light
/// chosen by the scene's light sampler (divided by its probability): by every light's importance
/// (exhaustive), from the light BVH, which picks an area light's triangle, or by power.
pub fn direct_lighting(tracer: &mut Tracer, hit: &SurfaceHit, stream: &mut Stream) -> Vec3 {
    if tracer.world.lights.effective_kind() == LightSamplerKind::All {
        return each_light_once(tracer, hit, stream);
    }
    // Deeper vertices choose from the light set itself: the pixel's state is never read.
    next_event(tracer, &mut PixelState::outside_pixel(), hit, stream, 0)
}

/// [`next_event`] at a deeper vertex (a gather's or a bounce's hit) where every light is
/// sampled: one sample of each light, in light order. Kept apart from the camera hit's
/// stratified sets, whose setup the gathers' hits would otherwise pay for.
fn each_light_once(tracer: &mut Tracer, hit: &SurfaceHit, stream: &mut Stream) -> Vec3 {
    let world = tracer.world;
    let mut sum = Vec3::ZERO;
    for light in &world.lights.lights {
        let u = if light.is_sampled() { stream.next2() } else { skip2(stream) };
        sum += light_sample_radiance(tracer, hit, light, None, 1.0, u);
    }
    sum
}

/// [`direct_lighting`] at a camera hit: where every light is sampled, an area light takes its
/// `nsamples` points (pbrt-v3's light samples per camera sample), stratified over its surface
/// ([`Stream::set2`]) and averaged. Deeper vertices (bounces, gathers) take one, as pbrt does.
/// Where one light is chosen, the choice reads the pixel's state `pixel`.
pub fn camera_direct_lighting(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    stream: &mut Stream,
) -> Vec3 {
    next_event(tracer, pixel, hit, stream, 1)
}

/// [`camera_direct_lighting`] with `factor` × each light's `nsamples` (a penumbra pixel's:
/// [`super::adaptive::PixelPlan::light_factor`]).
pub fn camera_direct_lighting_times(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    stream: &mut Stream,
    factor: u32,
) -> Vec3 {
    next_event(tracer, pixel, hit, stream, factor.max(1))
}

/// The largest share one light may have of the exhaustive sampler's importance at a camera hit
/// that chooses [`CAMERA_LIGHTS`] lights instead of one (`camera_chosen_lights`).
pub const CAMERA_SPREAD_SHARE: f32 = 0.15;

/// Next-event estimation at `hit`; `light_samples` 0 at deeper vertices (one sample a light),
/// else the factor of each light's `nsamples` at a camera hit (whose light choice reads `pixel`).
fn next_event(
    tracer: &mut Tracer,
    pixel: &mut PixelState,
    hit: &SurfaceHit,
    stream: &mut Stream,
    light_samples: u32,
) -> Vec3 {
    let lights = &tracer.world.lights;
    let kind = lights.effective_kind();
    if kind == LightSamplerKind::All {
        let mut sum = Vec3::ZERO;
        for light in &lights.lights {
            let n = if light_samples > 0 { light.samples() * light_samples } else { 1 };
            if !light.is_sampled() {
                skip2(stream);
                sum += light_sample_radiance(tracer, hit, light, None, 1.0, Vec2::ZERO);
            } else if n == 1 {
                sum += light_sample_radiance(tracer, hit, light, None, 1.0, stream.next2());
            } else {
                // The light is seen from the hit once for its n points.
                let set = stream.set2(n);
                let Some(view) = light.seen_from(hit.position).filter(|_| hit.reflectance != Vec3::ZERO) else {
                    continue;
                };
                for first in (0..n).step_by(4) {
                    let points = (first..n.min(first + 4)).map(|j| set.point(j));
                    sum += reflected_light_samples(tracer, hit, points.map(|u| view.sample(u)), n as f32);
                }
            }
        }
        return sum;
    }
    if light_samples > 0 && kind != LightSamplerKind::Power {
        return camera_chosen_lights(tracer, pixel, hit, stream);
    }
    let (u_pick, u_point) = (stream.next(), stream.next2());
    if kind == LightSamplerKind::Power {
        return match lights.choose(u_pick) {
            Some((light, probability)) => light_sample_radiance(tracer, hit, light, None, probability, u_point),
            None => Vec3::ZERO,
        };
    }
    match lights.sample_rest(hit.position, hit.normal, u_pick) {
        Some(LightChoice { id, probability, rest }) => {
            let light = &lights.lights[id.light as usize];
            light_sample_radiance(tracer, hit, light, id.triangle, probability, joint_point(rest, u_point))
        }
        None => Vec3::ZERO,
    }
}

/// Direct light at a camera hit where lights are chosen by importance (the exhaustive
/// sampler, the light BVH; not `power`, today's comparison arm). A receiver among comparable
/// lights, whose noise is which of them its shadow rays try, takes several, each chosen by one
/// point of a [`Stream::set2`] (so the pixel's choices stay one stratified set) and weighted
/// by their count. The exhaustive sampler knows the spread, the largest light's share of the
/// importance: above [`CAMERA_SPREAD_SHARE`] the hit takes one light (from the numbers
/// [`direct_lighting`] draws), else two in a scene of fewer than [`FOUR_LIGHTS_FROM`] lights
/// and [`CAMERA_LIGHTS`] from there. The BVH does not know the spread and always takes
/// [`CAMERA_LIGHTS`]. A supersampled pixel ([`PixelState::supersampled`]), whose many positions
/// already average many choices, takes one with either sampler. The count is a function of
/// the receiver alone, so the estimate stays unbiased. Five dimensions
/// (docs/light-sampling.md, "Edges").
fn camera_chosen_lights(tracer: &mut Tracer, pixel: &mut PixelState, hit: &SurfaceHit, stream: &mut Stream) -> Vec3 {
    let lights = &tracer.world.lights;
    let (u_pick, u_point) = (stream.next(), stream.next2());
    let spread = match lights.knows_spread() {
        true if lights.lights.len() < FOUR_LIGHTS_FROM => 2,
        _ => CAMERA_LIGHTS as usize,
    };
    let set = stream.set2(spread as u32);
    let receiver = receiver_of(tracer.world, hit);
    let last = Vec2::new(u_pick, u_point.y);
    if pixel.supersampled {
        // Only the one choice is made, whatever the sampler.
        let mut chosen = [None];
        pixel.lights.sample_rest_each(lights, receiver, &[u_pick], &mut chosen);
        return one_light_radiance(tracer, hit, chosen[0], last);
    }
    let mut points = [last; CAMERA_LIGHTS as usize + 1];
    points.iter_mut().take(spread).enumerate().for_each(|(j, p)| *p = set.point(j as u32));
    // The spread's choices, then (only where the spread is known) the one light's by `u_pick`.
    let u: [f32; CAMERA_LIGHTS as usize + 1] = std::array::from_fn(|j| points[j].x);
    let mut chosen = [None; CAMERA_LIGHTS as usize + 1];
    let asked = if lights.knows_spread() { spread + 1 } else { spread };
    let share = pixel.lights.sample_rest_each(lights, receiver, &u[..asked], &mut chosen[..asked]);
    if share > CAMERA_SPREAD_SHARE {
        return one_light_radiance(tracer, hit, chosen[spread], last);
    }
    if hit.reflectance == Vec3::ZERO {
        return Vec3::ZERO;
    }
    // The `spread` lights' shadow rays leave one point: traced as one packet.
    let samples = points.iter().zip(&chosen).take(spread).filter_map(|(u, c)| {
        let LightChoice { id, probability, rest } = (*c)?;
        let sample = lights.lights[id.light as usize].sample_part(id.triangle, hit.position, joint_point(rest, *u));
        Some((sample, probability * spread as f32))
    });
    let mut radiance = [Vec3::ZERO; CAMERA_LIGHTS as usize];
    let mut segments = [(Vec3::ZERO, Vec3::ZERO, 0.0); CAMERA_LIGHTS as usize];
    let mut count = 0;
    for (r, segment) in samples.filter_map(|(s, p)| s.and_then(|s| unshadowed(hit, s, p))) {
        (radiance[count], segments[count]) = (r, segment);
        count += 1;
    }
    let blocked = tracer.occluded4(&segments[..count]);
    radiance[..count].iter().zip(blocked).filter(|(_, b)| !b).map(|(r, _)| *r).sum()
}

/// The shadow-tested sample at the point `u` on the one light a camera hit `chosen`.
fn one_light_radiance(tracer: &mut Tracer, hit: &SurfaceHit, chosen: Option<LightChoice>, u: Vec2) -> Vec3 {
    let Some(LightChoice { id, probability, rest }) = chosen else { return Vec3::ZERO };
    let light = &tracer.world.lights.lights[id.light as usize];
    light_sample_radiance(tracer, hit, light, id.triangle, probability, joint_point(rest, u))
}

/// From this many lights the exhaustive sampler's spread camera hits take [`CAMERA_LIGHTS`]
/// lights, below it two: on the many-light family's random quads (107 to 2,000, seeds 1 and 2)
/// four made its efficiency 1.0–2.4× that of two, while the conference room (32 lights) read
/// 0.76× and `scenes/showcase.pbrt` (26) ran 1.2× longer for the same error
/// (`docs/light-sampling.md`, "Four lights at spread hits").
pub const FOUR_LIGHTS_FROM: usize = 100;

/// Lights a camera hit among many comparable ones chooses (`camera_chosen_lights`): its
/// choices are cheap where the pixel keeps the sampler's importances or node weights
/// ([`crate::light::pixel`]), so the hit buys its variance down with shadow rays. Under the
/// light BVH, on the 2,000-quad scene of `bench --many-lights` (direct, 16 spp): relMSE 0.0153,
/// 0.0075, 0.0057, 0.0044 for 1 to 4, at render-thread instructions 1 : 1.17 : 1.33 for 2 to 4
/// (`docs/light-sampling.md`, "Kept node weights"); the exhaustive sampler's relMSE there went
/// from 0.0071 with two to 0.0042 with four ("Four lights at spread hits").
pub const CAMERA_LIGHTS: u32 = 4;

// Their shadow rays are one packet of four.
const _: () = assert!(CAMERA_LIGHTS <= 4);

/// What the pixel's kept light importances ([`crate::light::pixel`]) test a hit by: position,
/// shading normal, surface and one pixel's footprint at its distance.
#[inline]
pub(super) fn receiver_of(world: &World, hit: &SurfaceHit) -> Receiver {
    let footprint = world.camera.pixel_footprint(hit.distance);
    Receiver { position: hit.position, normal: hit.normal, surface_id: hit.surface_id, footprint }
}

/// The point on the chosen light from the choice's rescaled number `rest` (the light BVH's and
/// the exhaustive sampler's: [`crate::light::LightSet::sample_rest`]) and the second number of
/// the pair: over a pixel's stratified choices, the ones that fall on one light then keep their
/// strata on it in the first coordinate (`docs/light-sampling.md`, "Selection and point
/// together"). Without `rest` (power), the pair as drawn.
#[inline]
pub(super) fn joint_point(rest: Option<f32>, u: Vec2) -> Vec2 {
    match rest {
        Some(rest) => Vec2::new(rest, u.y),
        None => u,
    }
}

/// One shadow-tested sample of `light` (of its `triangle` alone, when given) chosen with
/// `probability`, as reflected radiance.
fn light_sample_radiance(
    tracer: &mut Tracer,
    hit: &SurfaceHit,
    light: &Light,
    triangle: Option<u32>,
    probability: f32,
    u: Vec2,
) -> Vec3 {
    if hit.reflectance == Vec3::ZERO {
        return Vec3::ZERO;
    }
    reflected_light_sample(tracer, hit, light.sample_part(triangle, hit.position, u), probability)
}

/// What `hit` reflects (Lambertian) from one light sample drawn with `probability` if nothing
/// shadows it, and the segment its shadow ray tests; `None` where the sample lies below the
/// surface.
fn unshadowed(hit: &SurfaceHit, sample: LightSample, probability: f32) -> Option<(Vec3, (Vec3, Vec3, f32))> {
    let cos = sample.direction.dot(hit.normal);
    if cos <= 0.0 || sample.direction.dot(hit.geometric_normal) <= 0.0 {
        return None;
    }
    let radiance = hit.reflectance * FRAC_1_PI * sample.weighted_radiance * (cos / probability);
    Some((radiance, (hit.spawn(sample.direction), sample.direction, sample.distance)))
}

/// The radiance `hit` reflects from one light sample drawn with `probability`, zero where the
/// sample is below the surface or shadowed.
fn reflected_light_sample(
    tracer: &mut Tracer,
    hit: &SurfaceHit,
    sample: Option<LightSample>,
    probability: f32,
) -> Vec3 {
    match sample.and_then(|s| unshadowed(hit, s, probability)) {
        Some((radiance, (origin, direction, distance))) if !tracer.occluded(origin, direction, distance) => radiance,
        _ => Vec3::ZERO,
    }
}

/// [`reflected_light_sample`] summed over up to four samples of one light, their shadow rays
/// traced as one packet ([`Tracer::occluded4`]).
fn reflected_light_samples(
    tracer: &mut Tracer,
    hit: &SurfaceHit,
    samples: impl Iterator<Item = Option<LightSample>>,
    probability: f32,
) -> Vec3 {
    let mut radiance = [Vec3::ZERO; 4];
    let mut segments = [(Vec3::ZERO, Vec3::ZERO, 0.0); 4];
    let mut count = 0;
    for (r, segment) in samples.flatten().filter_map(|s| unshadowed(hit, s, probability)).take(4) {
        (radiance[count], segments[count]) = (r, segment);
        count += 1;
    }
    let blocked = tracer.occluded4(&segments[..count]);
    radiance[..count].iter().zip(blocked).filter(|(_, b)| !b).map(|(r, _)| *r).sum()
}
