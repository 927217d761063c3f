//! The spacing bound (`docs/irradiance-caching.md` §3.8): records stop a gather within the
//! minimum spacing whatever the normal test says, so tiny geometry has a bounded record count.
use glam::Vec3;
use irrgrad::cache::{Cache, CacheSettings, FrameFallback, LookupParams, LookupScratch, Record};

/// A record at `p` with normal `n`, radius 1 and minimum radius `min_radius`.
fn record(p: Vec3, n: Vec3, e: f32, min_radius: f32) -> Record {
    Record {
        id: 0,
        position: p,
        normal: n.normalize(),
        irradiance: Vec3::splat(e),
        rotational_gradient: [Vec3::ZERO; 3],
        translational_gradient: [Vec3::ZERO; 3],
        radius: 1.0,
        raw_radius: 1.0,
        min_radius,
        max_radius: 1.0,
        axis: Vec3::ZERO,
        minor_radius: 0.0,
    }
}

/// A 400k-triangle fractal terrain at 48², face normals (the mesh has none and is not loaded
/// through the scene loader), so neighbouring lookups fail the normal test.
fn tiny_terrain() -> (irrgrad::embree::Device, irrgrad::world::World) {
    let mesh = irrgrad_cli::procedural::terrain(400_000);
    let desc = irrgrad::scene::mesh_scene(std::path::Path::new("terrain"), mesh);
    let device = irrgrad::embree::Device::new("").unwrap();
    let world = irrgrad::world::World::build(&device, &desc, 48, 48).unwrap();
    (device, world)
}

fn params(bound: u32) -> LookupParams {
    LookupParams { spacing_bound: bound, ..LookupParams::new(&CacheSettings::default()) }
}

#[test]
fn records_within_the_minimum_spacing_answer_a_lookup_the_normal_test_refuses() {
    let bounds = (Vec3::splat(-2.0), Vec3::splat(2.0));
    let mut cache = Cache::new(bounds, 0.1, false);
    // Three records 0.02 away, tilted 40° from the query's normal (√(1 − cos 40°) ≈ 0.48 > a)
    // towards it (so that they pass the behind test).
    let tilt = |phi: f32| {
        Vec3::new(40f32.to_radians().sin() * phi.cos(), 40f32.to_radians().sin() * phi.sin(), 40f32.to_radians().cos())
    };
    for (i, phi) in [0.0f32, 2.0, 4.0].into_iter().enumerate() {
        let p = Vec3::new(0.02 * phi.cos(), 0.02 * phi.sin(), 0.0);
        cache.insert(record(p, tilt(phi + std::f32::consts::PI), 1.0 + i as f32, 0.5));
    }
    let mut scratch = LookupScratch::default();
    let q = (Vec3::ZERO, Vec3::Z);
    assert!(cache.interpolate(q.0, q.1, &params(0), &mut scratch).is_none(), "off: the normal test refuses all");
    // a·R_min = 0.05 > 0.02: three records within the spacing; a bound of 3 uses them, 4 does not.
    let hit = cache.interpolate(q.0, q.1, &params(3), &mut scratch).expect("bounded lookup");
    assert!(hit.bounded && hit.records == 3);
    assert!(hit.irradiance.x > 1.0 && hit.irradiance.x < 3.0, "{}", hit.irradiance);
    assert!(cache.interpolate(q.0, q.1, &params(4), &mut scratch).is_none());
    // Below the bound's count the refused records can still be blended (§3.10 sign 1): the
    // same weighted mean the bound of 3 gave.
    let blended = cache.blend_refused(None, q.0, q.1, &mut scratch).expect("three refused records");
    assert_eq!((blended.irradiance, blended.records), (hit.irradiance, 3));
    // Beyond the minimum spacing (a·R_min = 0.001 < 0.02) the bound does not apply.
    let mut far = Cache::new(bounds, 0.1, false);
    for phi in [0.0f32, 2.0, 4.0] {
        let p = Vec3::new(0.02 * phi.cos(), 0.02 * phi.sin(), 0.0);
        far.insert(record(p, tilt(phi + std::f32::consts::PI), 1.0, 0.01));
    }
    assert!(far.interpolate(q.0, q.1, &params(1), &mut scratch).is_none());
    // A record facing away (n · n_i ≤ 0) never counts.
    let mut away = Cache::new(bounds, 0.1, false);
    away.insert(record(Vec3::new(0.01, 0.0, 0.0), -Vec3::Z, 1.0, 0.5));
    assert!(away.interpolate(q.0, q.1, &params(1), &mut scratch).is_none());
}

/// Tiny geometry: a 400k-triangle fractal terrain at 48², face normals, so neighbouring lookups
/// fail the normal test. With the bound (k = 2) the records stay near two per minimum-spacing
/// disc (radius 4 px, about 50 px): a fraction of the unbounded count.
#[test]
fn tiny_geometry_makes_a_bounded_number_of_records() {
    use irrgrad::integrator::irradiance_cache::IrradianceCacheIntegrator;
    use irrgrad::integrator::RenderOptions;
    let (_device, world) = tiny_terrain();
    let records = |bound: u32| {
        // Records, not the bounce frame the forecast would choose here (§3.11).
        let s = CacheSettings { spacing_bound: bound, frame_fallback: FrameFallback::Off, ..CacheSettings::default() };
        let out = IrradianceCacheIntegrator::new(s)
            .render_with_stats(&world, &RenderOptions { spp: 2, threads: 2, ..Default::default() })
            .unwrap();
        out.stats
    };
    let (off, on) = (records(0), records(2));
    let pixels = (48 * 48) as f64;
    assert!(off.records as f64 > 0.15 * pixels, "unbounded: {} records", off.records);
    assert!((on.records as f64) < 0.5 * off.records as f64, "bounded {} vs unbounded {}", on.records, off.records);
    assert!((on.records as f64) < 0.1 * pixels, "bounded: {} records", on.records);
    assert!(on.bounded_lookup_rate > 0.0);
}

/// Fewer gather rays below a pixel (`docs/irradiance-caching.md` §3.9), on the same terrain:
/// records whose footprint a·R is below a pixel where lookups fail get the pilot plus a share of
/// the extras, so the rays per record drop, while the image stays within the full-ray image's own
/// noise (measured by a second full-ray render with another seed) and unbiased; records that
/// were not reduced kept the full first pass.
#[test]
fn tiny_geometry_gathers_fewer_rays_within_the_noise() {
    use irrgrad::cache::gather::strata;
    use irrgrad::integrator::irradiance_cache::{CacheStats, IrradianceCacheIntegrator};
    use irrgrad::integrator::RenderOptions;
    use irrgrad_math::metrics::compare;
    use irrgrad_math::sampler::{Sampler, SamplerKind};
    let (_device, world) = tiny_terrain();
    let render = |footprint_rays: u32, seed: u32| -> (Vec<Vec3>, CacheStats) {
        let s = CacheSettings { footprint_rays, frame_fallback: FrameFallback::Off, ..CacheSettings::default() };
        let sampler = Sampler { seed, ..Sampler::of(SamplerKind::Sobol) };
        let out = IrradianceCacheIntegrator::new(s)
            .render_with_stats(&world, &RenderOptions { spp: 2, threads: 2, sampler, aov: true, ..Default::default() })
            .unwrap();
        (out.film.rgb_layer("indirect").expect("an indirect layer").to_vec(), out.stats)
    };
    let defaults = CacheSettings::default();
    let (full, full_stats) = render(0, 0);
    let (other, _) = render(0, 1);
    let (reduced, stats) = render(defaults.footprint_rays, 0);
    assert_eq!(full_stats.footprint_reduced_records, 0);
    let per_record = |s: &CacheStats| s.gather_rays as f64 / s.records_created.max(1) as f64;
    assert!(
        stats.footprint_reduced_records as f64 > 0.3 * stats.records_created as f64,
        "{} of {} records reduced",
        stats.footprint_reduced_records,
        stats.records_created
    );
    assert!(
        per_record(&stats) < 0.7 * per_record(&full_stats),
        "rays per record {} vs full {}",
        per_record(&stats),
        per_record(&full_stats)
    );
    // Every record not reduced traced the full first pass M·N (plus the pilots set aside).
    let (m, n) = strata(defaults.gather_rays);
    let kept = (stats.records_created as u64 - stats.footprint_reduced_records) * (m * n) as u64;
    assert!(stats.gather_rays >= kept + stats.footprint_pilot_rays);
    // Within the noise: the reduced indirect image is closer to the full-ray one than a second
    // full-ray render (another seed) is (measured: 0.0013 against 0.026), and its mean is the
    // same within 1 % (measured 0.6 %; the second seed's 0.2 %).
    let noise = compare(&other, &full, None).mean_abs_rel;
    let change = compare(&reduced, &full, None).mean_abs_rel;
    assert!(noise > 0.0 && change < 0.5 * noise, "change {change} vs full-ray noise {noise}");
    let mean = |img: &[Vec3]| img.iter().map(|c| c.element_sum() as f64).sum::<f64>() / img.len() as f64;
    let bias = (mean(&reduced) / mean(&full) - 1.0).abs();
    assert!(bias < 0.01, "mean moved by {bias}");
}

/// The fallback to bounce rays (`docs/irradiance-caching.md` §3.10), on the same terrain at 4 spp:
/// where records are predicted not to be reused, samples take a few bounce rays instead of a
/// record, so fewer records and gather rays are made; the image is the same for any thread
/// count, and its indirect light keeps the mean of the cache without the fallback (both estimate
/// the same irradiance) within 2 %.
#[test]
fn tiny_geometry_falls_back_to_bounce_rays() {
    use irrgrad::integrator::irradiance_cache::{CacheStats, IrradianceCacheIntegrator};
    use irrgrad::integrator::RenderOptions;
    let (_device, world) = tiny_terrain();
    let render = |fallback_rays: u32, threads: usize| -> (Vec<Vec3>, CacheStats) {
        let s = CacheSettings { fallback_rays, frame_fallback: FrameFallback::Off, ..CacheSettings::default() };
        let out = IrradianceCacheIntegrator::new(s)
            .render_with_stats(&world, &RenderOptions { spp: 4, threads, aov: true, ..Default::default() })
            .unwrap();
        (out.film.rgb_layer("indirect").expect("an indirect layer").to_vec(), out.stats)
    };
    let (off, off_stats) = render(0, 2);
    let (on, stats) = render(CacheSettings::default().fallback_rays, 2);
    assert_eq!(off_stats.fallback_samples, 0);
    assert!(stats.fallback_samples > 0, "no sample fell back");
    assert_eq!(stats.fallback_rays, stats.fallback_samples * CacheSettings::default().fallback_rays as u64);
    assert!(stats.records < off_stats.records, "records {} vs {}", stats.records, off_stats.records);
    assert!(
        stats.gather_rays + stats.fallback_rays < off_stats.gather_rays,
        "rays {} + {} vs {}",
        stats.gather_rays,
        stats.fallback_rays,
        off_stats.gather_rays
    );
    let (one_thread, _) = render(CacheSettings::default().fallback_rays, 1);
    assert!(on == one_thread, "the image depends on the thread count");
    let mean = |img: &[Vec3]| img.iter().map(|c| c.element_sum() as f64).sum::<f64>() / img.len() as f64;
    let (m_on, m_off) = (mean(&on), mean(&off));
    assert!((m_on / m_off - 1.0).abs() < 0.02, "indirect mean {m_on} vs {m_off}");
}

/// The frame's forecast (`docs/irradiance-caching.md` §3.11) on the same terrain at 1 spp:
/// records there would cost many times the bounce rays that reach the same error, so the frame
/// takes its irradiance from bounce rays at every sample (as many as the forecast chose, of 1 to
/// `fallback-rays`) and makes no record;
/// `--stats` says so. The forecast and the image do not depend on the thread count, and the
/// indirect light keeps the records' mean (both estimate the same irradiance) within 3 %.
#[test]
fn the_forecast_hands_tiny_geometry_at_one_sample_to_bounce_rays() {
    use irrgrad::integrator::irradiance_cache::{CacheStats, IrradianceCacheIntegrator};
    use irrgrad::integrator::RenderOptions;
    let (_device, world) = tiny_terrain();
    let render = |frame_fallback, threads: usize| -> (Vec<Vec3>, CacheStats) {
        let s = CacheSettings { frame_fallback, ..CacheSettings::default() };
        let out = IrradianceCacheIntegrator::new(s)
            .render_with_stats(&world, &RenderOptions { spp: 1, threads, aov: true, ..Default::default() })
            .unwrap();
        (out.film.rgb_layer("indirect").expect("an indirect layer").to_vec(), out.stats)
    };
    let (auto, stats) = render(FrameFallback::Auto, 2);
    let forecast = stats.forecast.clone().expect("a forecast");
    assert!(forecast.bounce_sampling, "{forecast:?}");
    assert!(forecast.bounce_error.powi(2) * forecast.bounce_rays < forecast.cache_error.powi(2) * forecast.cache_rays);
    assert_eq!((stats.records, stats.gather_rays), (0, 0));
    assert!(stats.fallback_samples > 0);
    assert!((1..=CacheSettings::default().fallback_rays).contains(&forecast.bounce_rays_per_sample));
    assert_eq!(stats.fallback_rays, stats.fallback_samples * forecast.bounce_rays_per_sample as u64);
    let (one_thread, one_stats) = render(FrameFallback::Auto, 1);
    assert!(auto == one_thread, "the image depends on the thread count");
    assert_eq!(one_stats.forecast, Some(forecast));
    let (records, record_stats) = render(FrameFallback::Off, 2);
    assert!(record_stats.forecast.is_none() && record_stats.records > 0);
    let mean = |img: &[Vec3]| img.iter().map(|c| c.element_sum() as f64).sum::<f64>() / img.len() as f64;
    let (m_auto, m_records) = (mean(&auto), mean(&records));
    assert!((m_auto / m_records - 1.0).abs() < 0.03, "indirect mean {m_auto} vs {m_records}");
}
