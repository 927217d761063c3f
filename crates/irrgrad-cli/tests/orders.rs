//! The cache-filling orders (§4 of docs/irradiance-caching.md): pixel coverage of every
//! order, the integrator's shading count, equal images without interpolation, thread-count
//! determinism, and the measured error of each order on the write-up scene (§6.3).
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use common::{indirect_of, load_writeup};
use irrgrad::cache::order::{hierarchical_levels, OrderKind, PassKind, PrepassOrder, OVERTURE_STRIDE, PSR_STRIDE};
use irrgrad::cache::CacheSettings;
use irrgrad::embree::Device;
use irrgrad::film::Aov;
use irrgrad::integrator::irradiance_cache::{CacheRender, CacheStats, IrradianceCacheIntegrator};
use irrgrad::integrator::{RenderOptions, RenderOutput};
use irrgrad::world::World;
use irrgrad_cli::bench::cache::BenchSettings;
use irrgrad_math::metrics::compare;
use irrgrad_math::settings::Choice;

fn world(w: u32, h: u32) -> World {
    World::build(&Device::new("").unwrap(), &load_writeup(), w, h).unwrap()
}

/// The user orders (the deterministic ones; shared-* are benchmark arms) with each prepass order.
fn user_orders() -> Vec<(OrderKind, PrepassOrder)> {
    let mut v = Vec::new();
    for o in OrderKind::DETERMINISTIC {
        if o == OrderKind::Prepass {
            v.extend(PrepassOrder::VARIANTS.iter().map(|&p| (o, p)));
        } else {
            v.push((o, PrepassOrder::default()));
        }
    }
    v
}

/// The cache in `order` (1 spp, AOVs on), changed by `f`, rendered on `threads` threads.
fn render_order(
    world: &World,
    order: OrderKind,
    prepass: PrepassOrder,
    threads: usize,
    f: impl Fn(&mut IrradianceCacheIntegrator, &mut RenderOptions),
) -> CacheRender {
    let mut cache =
        IrradianceCacheIntegrator::new(CacheSettings { order, prepass_order: prepass, ..Default::default() });
    let mut opts = RenderOptions { spp: 1, threads, aov: true, ..Default::default() };
    f(&mut cache, &mut opts);
    cache.render_with_stats(world, &opts).unwrap()
}

/// The cache's figures of a cache render.
fn stats(out: &CacheRender) -> &CacheStats {
    &out.stats
}

#[test]
fn every_order_visits_each_pixel_exactly_once_for_shading() {
    let mut all = user_orders();
    all.push((OrderKind::SharedPsr, PrepassOrder::default()));
    all.push((OrderKind::SharedPrepass, PrepassOrder::default()));
    for (w, h) in [(1, 1), (37, 23), (64, 64), (16, 1), (3, 50), (130, 17)] {
        for &(kind, pre) in &all {
            let passes = kind.with_prepass(pre, 0.75).passes(w, h);
            let (mut shaded, mut filled) = (vec![0u32; (w * h) as usize], vec![0u32; (w * h) as usize]);
            for p in &passes {
                for &i in &p.pixels {
                    let counts = if p.shade { &mut shaded } else { &mut filled };
                    counts[i as usize] += 1;
                }
                if matches!(p.kind, PassKind::Snapshot | PassKind::Reshade) {
                    assert!(p.pixels.windows(2).all(|w| w[0] < w[1]), "{kind:?}: snapshot pass not in raster order");
                }
            }
            assert!(shaded.iter().all(|&c| c == 1), "{kind:?} {pre:?} {w}x{h}: a pixel is not shaded exactly once");
            // The prepass visits every pixel once more before shading (the overture only its
            // low-resolution lattice); other orders never.
            let prepass = matches!(kind, OrderKind::Prepass | OrderKind::SharedPrepass);
            let visits = |i: u32| match pre {
                PrepassOrder::Overture => (i % w) % OVERTURE_STRIDE == 0 && (i / w) % OVERTURE_STRIDE == 0,
                _ => true,
            };
            assert!(
                (0..w * h).all(|i| filled[i as usize] == (prepass && visits(i)) as u32),
                "{kind:?} {pre:?} {w}x{h}: prepass visits"
            );
        }
    }
    // The hierarchy has 1 + 2·log2 S levels when the image is large enough; the lattice first.
    let levels = hierarchical_levels(64, 64, PSR_STRIDE);
    assert_eq!(levels.len(), 1 + 2 * PSR_STRIDE.trailing_zeros() as usize);
    assert_eq!(levels[0], vec![0, 16, 32, 48, 1024, 1040, 1056, 1072, 2048, 2064, 2080, 2096, 3072, 3088, 3104, 3120]);
    assert_eq!(levels[1].len(), 16, "centres of the stride-16 cells");
    assert_eq!(levels.last().unwrap().len(), 64 * 64 / 2, "the finest edges are half the pixels");
}

#[test]
fn the_integrator_shades_each_pixel_once() {
    let (w, h) = (37, 23);
    let world = world(w, h);
    for (order, pre) in user_orders() {
        let out = render_order(&world, order, pre, 2, |c, _| c.settings.gather_rays = 64);
        let st = stats(&out);
        assert_eq!(st.shading_visits, (w * h) as u64, "{order:?}");
        let lattice = (w.div_ceil(OVERTURE_STRIDE) * h.div_ceil(OVERTURE_STRIDE)) as u64;
        let prepass_visits = match (order, pre) {
            (OrderKind::Prepass, PrepassOrder::Overture) => lattice,
            (OrderKind::Prepass, _) => (w * h) as u64,
            _ => 0,
        };
        assert_eq!(st.prepass_visits, prepass_visits, "{order:?} {pre:?}");
        assert_eq!(st.records_per_pass.len(), st.passes);
    }
}

fn layer<'a>(out: &'a RenderOutput, name: &str) -> &'a Aov {
    &out.film.layers.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("no layer {name}")).1
}

#[test]
fn without_interpolation_every_order_gives_the_same_image() {
    // Every sample gathers its own record (keyed by pixel and sample) and uses only it, so the
    // order cannot matter: images are bit-identical.
    let world = world(37, 23);
    let off = |c: &mut IrradianceCacheIntegrator, o: &mut RenderOptions| {
        c.settings.interpolate = false;
        c.settings.gather_rays = 64;
        o.spp = 2;
    };
    let base = render_order(&world, OrderKind::Scanline, PrepassOrder::default(), 2, off);
    assert_eq!(stats(&base).lookup_hit_rate, 0.0);
    for (order, pre) in user_orders() {
        let out = render_order(&world, order, pre, 2, off);
        assert!(out.film.pixels == base.film.pixels, "{order:?} {pre:?}: image differs");
        assert!(layer(&out, "indirect") == layer(&base, "indirect"), "{order:?} {pre:?}: indirect differs");
    }
    // With interpolation the orders do differ (the test above can fail).
    let psr = render_order(&world, OrderKind::Psr, PrepassOrder::default(), 2, |c, _| c.settings.gather_rays = 64);
    let scan =
        render_order(&world, OrderKind::Scanline, PrepassOrder::default(), 2, |c, _| c.settings.gather_rays = 64);
    assert!(psr.film.pixels != scan.film.pixels);
}

#[test]
fn parallel_orders_do_not_depend_on_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let world = world(48, 40);
    // The last case: a laxer prepass (1.25·a) makes the shading pass miss and re-shade.
    let orders = user_orders().into_iter().filter(|(o, _)| *o != OrderKind::Scanline).map(|(o, p)| (o, p, 0.75));
    for (order, pre, scale) in orders.chain([(OrderKind::Prepass, PrepassOrder::CoarseToFine, 1.25)]) {
        let mut outs = Vec::new();
        for threads in [1, 2, 7] {
            let path = dir.path().join(format!("{order:?}{pre:?}{scale}{threads}.irc"));
            let out = render_order(&world, order, pre, threads, |c, _| {
                c.settings.gather_rays = 128;
                c.settings.prepass_error_scale = scale;
                c.files.cache_out = Some(path.clone());
            });
            if scale > 1.0 {
                assert!(stats(&out).reshaded_pixels > 0, "no pixel re-shaded");
            }
            assert_eq!(out.threads, threads);
            let records = stats(&out).records;
            outs.push((out.output.film, std::fs::read(&path).unwrap(), records));
        }
        for o in &outs[1..] {
            assert!(o.0 == outs[0].0, "{order:?} {pre:?}: images (or layers) differ between thread counts");
            assert!(o.1 == outs[0].1, "{order:?} {pre:?}: record lists differ between thread counts");
        }
        assert!(outs[0].2 > 0);
    }
}

/// A cache figure by its `--stats` name, as a number.
fn stat(s: &CacheStats, key: &str) -> f64 {
    match key {
        "records" => s.records as f64,
        "passes" => s.passes as f64,
        "mean_one_sidedness" => s.mean_one_sidedness,
        "shading_misses" => s.shading_misses as f64,
        "reshaded_pixels" => s.reshaded_pixels as f64,
        "lookups" => s.lookups as f64,
        _ => panic!("no cache stat {key}"),
    }
}

/// §6.3: each order at equal settings on the write-up scene at 128², indirect buffer against
/// the same-sample reference (1024 bounce rays per camera sample; cached under target/).
#[test]
fn orders_on_the_writeup_scene() {
    // The lab's scenes are the repository's (the tests run in the crate's folder).
    irrgrad_cli::dirs::init(irrgrad_cli::dirs::Dirs::at(&common::repo_root())).unwrap();
    let size = 128;
    let world = world(size, size);
    let bench = BenchSettings {
        size,
        reference_paths: 1024,
        reference_dir: Some(common::repo_path("target/bench-references")),
        ..Default::default()
    };
    let (_, reference) = bench.same_sample(&world).unwrap();
    let mut rows = Vec::new();
    eprintln!("order            records  passes  seconds  indirect MARE  relMSE    one-sidedness  shading misses  re-shaded px");
    for (order, pre) in user_orders() {
        let out = render_order(&world, order, pre, 2, |_, _| {});
        let e = compare(&indirect_of(&out), &reference, None);
        let n = |k: &str| stat(stats(&out), k);
        let name = if order == OrderKind::Prepass { format!("prepass/{pre:?}") } else { format!("{order:?}") };
        eprintln!(
            "{name:<16} {:>7} {:>7} {:>8.3} {:>14.4} {:>9.5} {:>13.3} {:>15} {:>13}",
            n("records"),
            n("passes"),
            out.seconds,
            e.mean_abs_rel,
            e.rel_mse,
            n("mean_one_sidedness"),
            n("shading_misses"),
            n("reshaded_pixels")
        );
        rows.push((order, pre, e, n("records"), n("mean_one_sidedness"), n("shading_misses") / n("lookups")));
    }
    // The prepass threshold factor (a_prepass = f·a): records against shading-pass misses.
    eprintln!("prepass factor   records  shading misses (of lookups)  re-shaded px  indirect MARE  seconds");
    for f in [0.5, 0.75, 0.9, 1.0, 1.25] {
        let out = render_order(&world, OrderKind::Prepass, PrepassOrder::CoarseToFine, 2, |c, _| {
            c.settings.prepass_error_scale = f
        });
        let n = |k: &str| stat(stats(&out), k);
        let e = compare(&indirect_of(&out), &reference, None);
        eprintln!(
            "{f:<16} {:>7} {:>8} ({:.4}) {:>17} {:>14.4} {:>8.3}",
            n("records"),
            n("shading_misses"),
            n("shading_misses") / (size * size) as f64,
            n("reshaded_pixels"),
            e.mean_abs_rel,
            out.seconds
        );
    }
    let get = |o: OrderKind| rows.iter().find(|r| r.0 == o && r.1 == PrepassOrder::default()).unwrap();
    let (scan, psr, pre, rnd) =
        (get(OrderKind::Scanline), get(OrderKind::Psr), get(OrderKind::Prepass), get(OrderKind::Random));
    // Coarse-to-fine orders interpolate between records on several sides (§4.4): lower
    // one-sidedness than scanline's extrapolation from above and the left.
    assert!(psr.4 < scan.4, "psr one-sidedness {} vs scanline {}", psr.4, scan.4);
    assert!(pre.4 < scan.4, "prepass one-sidedness {} vs scanline {}", pre.4, scan.4);
    assert!(rnd.4 < scan.4, "random one-sidedness {} vs scanline {}", rnd.4, scan.4);
    // Measured (README table, 128² here and 512² in the benchmark): each order's indirect error
    // is below scanline's at the same threshold.
    for r in [psr, pre, rnd] {
        assert!(
            r.2.mean_abs_rel < scan.2.mean_abs_rel,
            "{:?}: indirect MARE {} vs scanline {}",
            r.0,
            r.2.mean_abs_rel,
            scan.2.mean_abs_rel
        );
    }
    // The stricter prepass leaves few misses to the shading pass.
    assert!(pre.5 < 0.05, "prepass: {:.3} of the shading lookups missed", pre.5);
    for r in &rows {
        assert!(r.2.mean_abs_rel < 0.2, "{:?}: indirect MARE {}", r.0, r.2.mean_abs_rel);
    }
}

/// Largest relative luminance difference of one pixel of `a` against `b` (dark pixels: against 0.001).
fn worst_luminance_error(a: &[glam::Vec3], b: &[glam::Vec3]) -> f32 {
    let lum = |c: &glam::Vec3| c.dot(glam::Vec3::new(0.2126, 0.7152, 0.0722));
    a.iter().zip(b).map(|(a, b)| (lum(a) - lum(b)).abs() / lum(b).max(1e-3)).fold(0.0, f32::max)
}

/// [`worst_luminance_error`] of the two `width`-wide images averaged over 3×3 pixels: a cache
/// image at 1 spp and 64 gather rays alternates by up to 30 % from pixel to pixel (neighbouring
/// pixels belong to different psr levels and see different records), which an interpolated
/// pixel averages away; a feature the interpolation lost spans several pixels and stays.
fn worst_local_luminance_error(a: &[glam::Vec3], b: &[glam::Vec3], width: usize) -> f32 {
    let box3 = |img: &[glam::Vec3]| -> Vec<glam::Vec3> {
        let height = img.len() / width;
        (0..img.len())
            .map(|p| {
                let (x, y) = (p % width, p / width);
                let (mut sum, mut n) = (glam::Vec3::ZERO, 0.0);
                for ny in y.saturating_sub(1)..(y + 2).min(height) {
                    for nx in x.saturating_sub(1)..(x + 2).min(width) {
                        sum += img[ny * width + nx];
                        n += 1.0;
                    }
                }
                sum / n
            })
            .collect()
    };
    worst_luminance_error(&box3(a), &box3(b))
}

/// A spot light's pool in the band of rows past the last lattice row: every neighbour of those
/// rows that is inside the image lies above the pool, in the dark, and agrees; interpolating
/// from them alone would extrapolate the pool away. Every pixel must keep its own value.
#[test]
fn pixel_selection_keeps_light_past_the_last_lattice_row() {
    use glam::Vec3;
    let (size, fov) = (64u32, 40.0f32);
    let wall = common::quad(
        Vec3::new(-3.0, -3.0, 0.0),
        Vec3::new(3.0, -3.0, 0.0),
        Vec3::new(3.0, 3.0, 0.0),
        Vec3::new(-3.0, 3.0, 0.0),
    );
    // The camera at z = 5 sees y in ±1.82 on the wall; the pool (radius ≈ 0.3 around y = -1.5)
    // covers rows ≈ 52–63, below the last lattice row (48, at y ≈ -0.94).
    let cos_total = (0.3f32 / 2.0).atan().cos();
    let spot = irrgrad::scene::LightDesc::Spot {
        position: Vec3::new(0.0, -1.5, 2.0),
        direction: Vec3::NEG_Z,
        intensity: Vec3::splat(20.0),
        cos_total,
        cos_falloff_start: cos_total,
        falloff: irrgrad::scene::SpotFalloff::Quartic,
    };
    let desc = common::scene(
        common::camera(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, fov),
        (size, size),
        &[Vec3::splat(0.8)],
        vec![common::shape(wall, 0, None)],
        vec![spot],
    );
    let w = common::world(&desc);
    let render = |selection: bool| {
        let settings =
            CacheSettings { order: OrderKind::Psr, pixel_selection: selection, gather_rays: 64, ..Default::default() };
        let adaptive = irrgrad::integrator::adaptive::AdaptiveSettings { edge_samples: 0 };
        let opts = RenderOptions { spp: 1, threads: 2, adaptive, ..Default::default() };
        IrradianceCacheIntegrator::new(settings).render_with_stats(&w, &opts).unwrap()
    };
    let (on, off) = (render(true), render(false));
    let lit = off.film.pixels.iter().filter(|c| c.x > 0.01).count();
    assert!(lit > 40, "the spot light's pool covers only {lit} pixels");
    assert!(on.stats.selected_pixels.unwrap() > 0, "nothing was interpolated");
    let worst = worst_luminance_error(&on.film.pixels, &off.film.pixels);
    assert!(worst < 0.05, "a pixel of the pool changed by {worst:.3} of its luminance");
}

/// Pixel selection on the psr order: it interpolates a good share of the write-up scene's
/// pixels, stays close to the image that shades every pixel, and never interpolates away a
/// thin object lying between lattice points (each pixel's own primary ray is checked).
#[test]
fn pixel_selection_interpolates_smooth_regions_and_keeps_thin_objects() {
    use glam::Vec3;
    let render = |world: &World, selection: bool| {
        let settings =
            CacheSettings { order: OrderKind::Psr, pixel_selection: selection, gather_rays: 64, ..Default::default() };
        // Without edge supersampling: an interpolated pixel takes no edge samples, so at 1 spp
        // the shaded image's 16-sample edge pixels would count as selection's error.
        let adaptive = irrgrad::integrator::adaptive::AdaptiveSettings { edge_samples: 0 };
        let opts = RenderOptions { spp: 1, threads: 2, adaptive, ..Default::default() };
        IrradianceCacheIntegrator::new(settings).render_with_stats(world, &opts).unwrap()
    };
    // 136 = 8·16 + 8: the bottom rows and right columns lie past the last lattice line, where the
    // spot light's pool on the floor is.
    let w = world(136, 136);
    let (on, off) = (render(&w, true), render(&w, false));
    let selected = on.stats.selected_pixels.unwrap();
    assert!(selected > 136 * 136 / 5, "only {selected} pixels selected");
    let e = compare(&on.film.pixels, &off.film.pixels, None);
    assert!(e.mean_abs_rel < 0.05, "selection changed the image by MARE {}", e.mean_abs_rel);
    let worst = worst_local_luminance_error(&on.film.pixels, &off.film.pixels, 136);
    assert!(worst < 0.3, "selection changed the luminance around a pixel by {worst:.3} of its own");

    // A white wall facing the camera with an emissive strip one pixel wide at column 5, between
    // the lattice columns 0 and 16: every strip pixel must keep the strip's radiance.
    let (size, fov) = (64u32, 40.0f32);
    // Pixel size at the strip's depth (4.5 from the camera): the strip covers column 5 whole.
    let half = (fov.to_radians() / 2.0).tan() * 4.5;
    let px = 2.0 * half / size as f32;
    let x0 = -half + 4.9 * px;
    let wall = common::quad(
        Vec3::new(-3.0, -3.0, 0.0),
        Vec3::new(3.0, -3.0, 0.0),
        Vec3::new(3.0, 3.0, 0.0),
        Vec3::new(-3.0, 3.0, 0.0),
    );
    let strip = common::quad(
        Vec3::new(x0, -3.0, 0.5),
        Vec3::new(x0 + 1.2 * px, -3.0, 0.5),
        Vec3::new(x0 + 1.2 * px, 3.0, 0.5),
        Vec3::new(x0, 3.0, 0.5),
    );
    let glow = irrgrad::scene::AreaEmission { radiance: Vec3::splat(50.0), two_sided: true, samples: 1 };
    let desc = common::scene(
        common::camera(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, fov),
        (size, size),
        &[Vec3::splat(0.8)],
        vec![common::shape(wall, 0, None), common::shape(strip, 0, Some(glow))],
        vec![irrgrad::scene::LightDesc::Point { position: Vec3::new(0.0, 0.0, 4.0), intensity: Vec3::splat(5.0) }],
    );
    let w = common::world(&desc);
    let (on, off) = (render(&w, true), render(&w, false));
    let strip_column: Vec<usize> = (0..size as usize)
        .map(|y| y * size as usize)
        .filter_map(|row| {
            (0..size as usize).map(|x| row + x).max_by(|&a, &b| off.film.pixels[a].x.total_cmp(&off.film.pixels[b].x))
        })
        .collect();
    for &p in &strip_column {
        assert!(off.film.pixels[p].x > 5.0, "pixel {p} is not on the strip: {}", off.film.pixels[p]);
        assert_eq!(on.film.pixels[p], off.film.pixels[p], "strip pixel {p} was interpolated");
    }
}
