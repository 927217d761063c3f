//! Temporary: sweep cache settings on the peer metric (not committed).
use irrgrad::bench::cache::BenchSettings;
use irrgrad::cache::order::OrderKind;
use irrgrad::cache::CacheSettings;
use irrgrad::embree::Device;
use irrgrad::integrator::irradiance_cache::IrradianceCacheIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::peers;
use irrgrad::world::World;

fn main() {
    let mut b = BenchSettings::default();
    b.threads = 2;
    b.reference_paths = 4096;
    b.reference_dir = Some(std::path::Path::new("/work/main/target/bench-references").to_path_buf());
    let device = Device::new("").unwrap();
    let desc = irrgrad::scene::load(&irrgrad::bench::cache::writeup_path()).unwrap();
    let world = World::build(&device, &desc, b.size, b.size).unwrap();
    let (reference, indirect) = b.same_sample(&world).unwrap();
    let direct: Vec<glam::Vec3> = reference.iter().zip(&indirect).map(|(r, i)| *r - *i).collect();
    let keep =
        peers::edge_mask(&direct, Some(&peers::geometry_buffer(&world)), b.size, b.size, &peers::light_pixels(&world));
    let args: Vec<String> = std::env::args().skip(1).collect();
    for arm in &args {
        // order:gather:adaptive:error:minspacing
        let f: Vec<&str> = arm.split(':').collect();
        let order = if f[0] == "psr" { OrderKind::Psr } else { OrderKind::Prepass };
        let mut s = CacheSettings { order, ..Default::default() };
        s.gather_rays = f[1].parse().unwrap();
        s.adaptive_rays = f[2].parse().unwrap();
        s.max_error = f[3].parse().unwrap();
        s.min_pixel_spacing = f[4].parse().unwrap();
        let cache = IrradianceCacheIntegrator::new(s);
        let mut best = f64::MAX;
        let mut err = 0.0;
        let mut recs = 0;
        for _ in 0..2 {
            let out = cache.render(&world, &RenderOptions { spp: 1, threads: 2, ..Default::default() }).unwrap();
            best = best.min(out.seconds);
            err = peers::luminance_mare(&out.film.pixels, &reference, &keep);
            recs = out.cache.as_ref().map(|s| s.records).unwrap_or(0);
        }
        println!("{arm:<28} records {recs:>6} time {best:.3} s error {err:.4}");
    }
}
