//! The film's clamp of bright camera samples (`irrgrad::sample_clamp`) in every integrator: on
//! the Cornell box, whose light is in view, no pixel exceeds the limit (a pixel is the mean of
//! clamped samples), none gets brighter, nor do its direct and indirect layers,
//! and a limit above every sample leaves the image's bits as they were. The cache runs its
//! one-pass order and the prepass, whose reshade pass replaces samples' values after a merge.
mod common;
use common::*;
use glam::Vec3;
use irrgrad::film::Film;
use irrgrad::integrator::{create, IntegratorKind, RenderOptions};
use irrgrad::sample_clamp::SampleClamp;
use irrgrad::scene::SceneDescription;

const SIZE: u32 = 32;

fn cornell_box(clamp: SampleClamp) -> SceneDescription {
    let mut desc = irrgrad::scene::load(&repo_path("scenes/cornell-box.pbrt")).expect("scenes/cornell-box.pbrt");
    desc.film.clamp = clamp;
    desc
}

/// `kind` with the command-line settings `flags` on the Cornell box under `clamp`, AOVs on.
fn render(kind: IntegratorKind, flags: &[(&str, &str)], clamp: SampleClamp) -> Film {
    let desc = cornell_box(clamp);
    let flags: Vec<(String, String)> = flags.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let created = create(kind, &desc.integrator, &flags).expect("integrator");
    let mut desc = desc;
    desc.film.width = SIZE;
    desc.film.height = SIZE;
    let world = world(&desc);
    let opts = RenderOptions {
        spp: 4,
        threads: 2,
        aov: true,
        sampler: created.sampler,
        adaptive: created.adaptive,
        ..Default::default()
    };
    created.integrator.render(&world, &opts).expect("render").film
}

/// An integrator checked: its name here, its kind and its command-line settings.
type Arm = (&'static str, IntegratorKind, Vec<(&'static str, &'static str)>);

/// The integrators and settings checked.
fn arms() -> Vec<Arm> {
    let cache = [("gather-rays", "64"), ("adaptive-rays", "16")];
    let with = |extra: (&'static str, &'static str)| cache.iter().copied().chain([extra]).collect::<Vec<_>>();
    vec![
        ("path", IntegratorKind::Path, vec![]),
        ("direct", IntegratorKind::Direct, vec![]),
        ("bruteforce", IntegratorKind::BruteForce, vec![("gather-rays", "16")]),
        ("cache, psr", IntegratorKind::IrradianceCache, with(("order", "psr"))),
        ("cache, prepass", IntegratorKind::IrradianceCache, with(("order", "prepass"))),
    ]
}

fn layer<'f>(film: &'f Film, name: &str) -> &'f [Vec3] {
    film.rgb_layer(name).unwrap_or_else(|| panic!("no {name} layer"))
}

#[test]
fn no_pixel_exceeds_the_limit_and_none_gets_brighter() {
    let limit = 0.2;
    let clamp = SampleClamp { max_component: limit, ..Default::default() };
    for (name, kind, flags) in arms() {
        let free = render(kind, &flags, SampleClamp::default());
        let clamped = render(kind, &flags, clamp);
        let over = free.pixels.iter().filter(|p| p.max_element() > limit).count();
        assert!(over >= 10, "{name}: only {over} pixels above {limit} unclamped: the test sees no clamp");
        for (i, (c, f)) in clamped.pixels.iter().zip(&free.pixels).enumerate() {
            assert!(c.max_element() <= limit * (1.0 + 1e-5), "{name}, pixel {i}: {c} above {limit}");
            assert!(c.cmple(*f * (1.0 + 1e-5) + 1e-6).all(), "{name}, pixel {i}: {c} brighter than {f}");
        }
        // The clamp scales a sample's layers with its image value: neither gets brighter.
        for part in ["direct", "indirect"] {
            for (i, (c, f)) in layer(&clamped, part).iter().zip(layer(&free, part)).enumerate() {
                assert!(c.cmple(*f * (1.0 + 1e-5) + 1e-6).all(), "{name}, {part} of pixel {i}: {c} above {f}");
            }
        }
        let dimmer = clamped.pixels.iter().zip(&free.pixels).filter(|(c, f)| c.max_element() < 0.99 * f.max_element());
        assert!(dimmer.count() >= over, "{name}: fewer pixels dimmed than were above the limit");
    }
}

#[test]
fn a_luminance_limit_holds_for_the_pixels_too() {
    let limit = 0.4;
    let clamp = SampleClamp { max_luminance: limit, ..Default::default() };
    for (name, kind, flags) in arms().into_iter().filter(|(n, ..)| ["path", "cache, prepass"].contains(n)) {
        let clamped = render(kind, &flags, clamp);
        for (i, c) in clamped.pixels.iter().enumerate() {
            let y = irrgrad_math::metrics::luminance(*c);
            assert!(y <= limit * (1.0 + 1e-5), "{name}, pixel {i}: luminance {y} above {limit}");
        }
    }
}

#[test]
fn a_limit_above_every_sample_changes_no_bit() {
    let clamp = SampleClamp { max_component: 1e9, max_luminance: 1e9 };
    for (name, kind, flags) in arms() {
        let (free, clamped) = (render(kind, &flags, SampleClamp::default()), render(kind, &flags, clamp));
        assert!(free.pixels == clamped.pixels, "{name}: the image changed");
        assert!(layer(&free, "direct") == layer(&clamped, "direct"), "{name}: the direct layer changed");
    }
}
