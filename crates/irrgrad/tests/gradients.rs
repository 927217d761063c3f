//! Finite-difference checks of the Ward & Heckbert gradients on real Embree
//! (checked as in docs/irradiance-caching.md §2.4–2.5).
//!
//! Scene: a receiver at z = 0 facing +z under a black ceiling at z = 2 with a rectangular hole
//! through which a constant white environment (L = 1) shines — the script's emitting rectangle
//! (x ∈ [−0.3, 1.5], y ∈ [−0.8, 0.9]); optionally a black occluder at z = 1
//! (x ∈ [0.2, 2], y ∈ [−2, 0.1]). The cache's irradiance is gathered light only, so the
//! "emitter" must reach the receiver through gather rays: a hole to the sky does exactly that.
//! Central differences use brute-force gathers of 262k rays with the same strata jitter at the
//! ± positions; the analytic irradiance (Lambert's polygon formula) cross-checks them.
mod common;
use common::parallelogram;
use glam::Vec3;
use irrgrad::cache::gather::GatherSamples;
use irrgrad::cache::gradients::harmonic_mean_distance;
use irrgrad::cache::gradients::{
    irradiance, ring_mean_tangent, rotational_gradient, rotational_gradient_with, translational_gradient,
};
use irrgrad::cache::Hemisphere;
use irrgrad::embree::Device;
use irrgrad::integrator::irradiance_cache::{gather_adaptive_at, gather_at};
use irrgrad::scene::{Geometry, LightDesc, Material, SceneDescription, Shape};
use irrgrad::world::{SurfaceHit, World};

const HOLE: [f32; 4] = [-0.3, 1.5, -0.8, 0.9]; // x0 x1 y0 y1 at z = 2
const OCC: [f32; 4] = [0.2, 2.0, -2.0, 0.1]; // at z = 1
const BRUTE_RAYS: u32 = 524_288;
const KEY: u64 = 0x5eed;

fn rect(x0: f32, x1: f32, y0: f32, y1: f32, z: f32) -> Shape {
    let mesh = parallelogram(Vec3::new(x0, y0, z), Vec3::new(x1 - x0, 0.0, 0.0), Vec3::new(0.0, y1 - y0, 0.0));
    Shape { geometry: Geometry::Triangles(mesh), material: 0, emission: None, alpha: None }
}

fn scene(occluder: bool) -> SceneDescription {
    let [x0, x1, y0, y1] = HOLE;
    let big = 400.0;
    let mut shapes = vec![
        rect(-big, x0, -big, big, 2.0),
        rect(x1, big, -big, big, 2.0),
        rect(x0, x1, -big, y0, 2.0),
        rect(x0, x1, y1, big, 2.0),
        rect(-big, big, -big, big, -0.01), // the receiver's floor (below the gather points)
    ];
    if occluder {
        shapes.push(rect(OCC[0], OCC[1], OCC[2], OCC[3], 1.0));
    }
    SceneDescription {
        materials: vec![Material::matte(Vec3::ZERO)],
        shapes,
        lights: vec![LightDesc::Infinite { radiance: Vec3::ONE }],
        ..Default::default()
    }
}

fn receiver(p: Vec3, n: Vec3) -> SurfaceHit {
    SurfaceHit {
        position: p,
        geometric_normal: n,
        normal: n,
        reflectance: Vec3::splat(0.5),
        wo: n,
        bsdf: Default::default(),
        emitted: Vec3::ZERO,
        light: None,
        distance: 1.0,
        surface_id: 0,
    }
}

fn brute(world: &World, p: Vec3, n: Vec3, rays: u32) -> GatherSamples {
    gather_at(world, &receiver(p, n), Hemisphere::Stratified, rays, 1, KEY)
}

fn rotate(v: Vec3, axis: Vec3, angle: f32) -> Vec3 {
    glam::Quat::from_axis_angle(axis, angle) * v
}

// ---- analytic irradiance (Lambert's polygon formula), as in the Python script ----
fn poly_e(p: glam::DVec3, n: glam::DVec3, verts: &[glam::DVec3]) -> f64 {
    let mut s = 0.0;
    for i in 0..verts.len() {
        let a = (verts[i] - p).normalize();
        let b = (verts[(i + 1) % verts.len()] - p).normalize();
        let c = a.cross(b);
        let lc = c.length();
        if lc < 1e-15 {
            continue;
        }
        s += lc.atan2(a.dot(b)) * n.dot(c / lc);
    }
    (0.5 * s).abs()
}

fn exact_e(p: Vec3, n: Vec3, occluder: bool) -> f64 {
    let (p, n) = (p.as_dvec3(), n.as_dvec3());
    let h = HOLE.map(|v| v as f64);
    let mut rects = vec![(h[0], h[1], h[2], h[3])];
    if occluder {
        let s = (2.0 - p.z) / (1.0 - p.z);
        let o = OCC.map(|v| v as f64);
        let (px0, px1) = (p.x + (o[0] - p.x) * s, p.x + (o[1] - p.x) * s);
        let (py0, py1) = (p.y + (o[2] - p.y) * s, p.y + (o[3] - p.y) * s);
        let mut out = Vec::new();
        for (a0, a1, b0, b1) in rects {
            let (ix0, ix1, iy0, iy1) = (a0.max(px0), a1.min(px1), b0.max(py0), b1.min(py1));
            if ix0 >= ix1 || iy0 >= iy1 {
                out.push((a0, a1, b0, b1));
                continue;
            }
            if a0 < ix0 {
                out.push((a0, ix0, b0, b1));
            }
            if ix1 < a1 {
                out.push((ix1, a1, b0, b1));
            }
            if b0 < iy0 {
                out.push((ix0, ix1, b0, iy0));
            }
            if iy1 < b1 {
                out.push((ix0, ix1, iy1, b1));
            }
        }
        rects = out;
    }
    let v = |x: f64, y: f64| glam::DVec3::new(x, y, 2.0);
    rects.iter().map(|&(a0, a1, b0, b1)| poly_e(p, n, &[v(a0, b0), v(a1, b0), v(a1, b1), v(a0, b1)])).sum()
}

/// One position's gradients (x, y components of channel 0) and their central differences.
struct Check {
    label: String,
    /// The same gradients from a gather of half the rays plus as many adaptive extras (§1.4).
    adaptive_rot: [f64; 2],
    adaptive_trans: [f64; 2],
    /// The adaptive gather's translational gradient with each stratum's samples summed rather
    /// than averaged (a wrong way to handle unequal sampling; must fail).
    summed_trans: [f64; 2],
    adaptive_e: f64,
    rot: [f64; 2],
    rot_per_ray: [f64; 2],
    trans: [f64; 2],
    fd_rot: [f64; 2],
    fd_trans: [f64; 2],
    exact_rot: [f64; 2],
    exact_trans: [f64; 2],
}

const H_T: f32 = 0.08;
const H_R: f32 = 0.06;

fn check(world: &World, p: Vec3, occluder: bool) -> Check {
    let n = Vec3::Z;
    let s = brute(world, p, n, BRUTE_RAYS);
    let (gr, gr_ray, gt) =
        (rotational_gradient(&s)[0], rotational_gradient_with(&s, true)[0], translational_gradient(&s)[0]);
    let half = BRUTE_RAYS / 2;
    let a = gather_adaptive_at(world, &receiver(p, n), Hemisphere::Stratified, half, half, 1, KEY);
    assert_eq!(a.gather_rays, (a.m * a.n) as u64 + half as u64, "the extras are all taken");
    assert!(a.samples.iter().any(|&c| c > 4), "the extras concentrate where the hemisphere varies");
    let (ar, at) = (rotational_gradient(&a)[0], translational_gradient(&a)[0]);
    let mut summed = a.clone();
    for (l, &c) in summed.radiance.iter_mut().zip(&a.samples) {
        *l *= c as f32;
    }
    let st = translational_gradient(&summed)[0];
    let e = |p: Vec3, n: Vec3| irradiance(&brute(world, p, n, BRUTE_RAYS)).x as f64;
    let mut fd_t = [0.0; 2];
    let mut fd_r = [0.0; 2];
    let mut ex_t = [0.0; 2];
    let mut ex_r = [0.0; 2];
    for (i, axis) in [Vec3::X, Vec3::Y].into_iter().enumerate() {
        fd_t[i] = (e(p + axis * H_T, n) - e(p - axis * H_T, n)) / (2.0 * H_T as f64);
        // Rotating n by +h about `axis` gives n_i × n = h·axis, so dE/dh = ∇_r · axis (§2.1).
        fd_r[i] = (e(p, rotate(n, axis, H_R)) - e(p, rotate(n, axis, -H_R))) / (2.0 * H_R as f64);
        let h = 1e-4;
        ex_t[i] = (exact_e(p + axis * h, n, occluder) - exact_e(p - axis * h, n, occluder)) / (2.0 * h as f64);
        ex_r[i] =
            (exact_e(p, rotate(n, axis, h), occluder) - exact_e(p, rotate(n, axis, -h), occluder)) / (2.0 * h as f64);
    }
    Check {
        adaptive_rot: [ar.x as f64, ar.y as f64],
        adaptive_trans: [at.x as f64, at.y as f64],
        summed_trans: [st.x as f64, st.y as f64],
        adaptive_e: irradiance(&a).x as f64,
        label: format!(
            "P=({:.1},{:.1}) occluder={occluder} E={:.4} exact {:.4}",
            p.x,
            p.y,
            irradiance(&s).x,
            exact_e(p, n, occluder)
        ),
        rot: [gr.x as f64, gr.y as f64],
        rot_per_ray: [gr_ray.x as f64, gr_ray.y as f64],
        trans: [gt.x as f64, gt.y as f64],
        fd_rot: fd_r,
        fd_trans: fd_t,
        exact_rot: ex_r,
        exact_trans: ex_t,
    }
}

/// Largest component error relative to the reference gradient's magnitude.
fn relative_error(g: [f64; 2], reference: [f64; 2]) -> f64 {
    let mag = (reference[0].powi(2) + reference[1].powi(2)).sqrt();
    (g[0] - reference[0]).abs().max((g[1] - reference[1]).abs()) / mag
}

/// The check the tests apply: both components within 5 % of |FD|.
fn agrees(g: [f64; 2], fd: [f64; 2]) -> bool {
    relative_error(g, fd) <= 0.05
}

fn run(occluder: bool) {
    let device = Device::new("").expect("embree device");
    let world = World::build(&device, &scene(occluder), 64, 64).expect("world");
    let positions = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.5, -0.3, 0.0), Vec3::new(-0.4, 0.5, 0.0)];
    let mut failures = Vec::new();
    for p in positions {
        let c = check(&world, p, occluder);
        println!("{}", c.label);
        println!(
            "  rot   W&H ({:+.5}, {:+.5})  per-ray tan ({:+.5}, {:+.5})  FD ({:+.5}, {:+.5})  exact ({:+.5}, {:+.5})  err {:.2}% (per-ray {:.2}%)",
            c.rot[0], c.rot[1], c.rot_per_ray[0], c.rot_per_ray[1], c.fd_rot[0], c.fd_rot[1], c.exact_rot[0], c.exact_rot[1],
            100.0 * relative_error(c.rot, c.fd_rot), 100.0 * relative_error(c.rot_per_ray, c.fd_rot)
        );
        println!(
            "  trans W&H ({:+.5}, {:+.5})  FD ({:+.5}, {:+.5})  exact ({:+.5}, {:+.5})  err {:.2}%  (FD vs exact {:.2}%)",
            c.trans[0], c.trans[1], c.fd_trans[0], c.fd_trans[1], c.exact_trans[0], c.exact_trans[1],
            100.0 * relative_error(c.trans, c.fd_trans), 100.0 * relative_error(c.fd_trans, c.exact_trans)
        );
        // The finite differences themselves must match the analytic ones (checks the check).
        // The brute-force differences must match the analytic ones (checks the check itself).
        assert!(relative_error(c.fd_trans, c.exact_trans) < 0.05, "{}: brute-force FD off the analytic value", c.label);
        assert!(relative_error(c.fd_rot, c.exact_rot) < 0.05, "{}: brute-force FD off the analytic value", c.label);

        println!(
            "  adaptive: E {:.4}  rot ({:+.5}, {:+.5}) err {:.2}%  trans ({:+.5}, {:+.5}) err {:.2}%  (summed strata {:.1}%)",
            c.adaptive_e, c.adaptive_rot[0], c.adaptive_rot[1], 100.0 * relative_error(c.adaptive_rot, c.fd_rot),
            c.adaptive_trans[0], c.adaptive_trans[1], 100.0 * relative_error(c.adaptive_trans, c.fd_trans),
            100.0 * relative_error(c.summed_trans, c.fd_trans)
        );
        let exact = exact_e(p, Vec3::Z, occluder);
        assert!(
            (c.adaptive_e - exact).abs() < 0.01 * exact,
            "{}: adaptive E {} vs exact {exact}",
            c.label,
            c.adaptive_e
        );
        if !agrees(c.adaptive_rot, c.fd_rot) {
            failures.push(format!("{}: adaptive rotational", c.label));
        }
        if !agrees(c.adaptive_trans, c.fd_trans) {
            failures.push(format!("{}: adaptive translational", c.label));
        }
        assert!(!agrees(c.summed_trans, c.fd_trans), "{}: summing unequal strata passed", c.label);
        if !agrees(c.rot, c.fd_rot) {
            failures.push(format!("{}: rotational", c.label));
        }
        if !agrees(c.trans, c.fd_trans) {
            failures.push(format!("{}: translational", c.label));
        }
        // A deliberately flipped sign must fail the same check.
        assert!(!agrees(c.rot.map(|v| -v), c.fd_rot), "{}: negated rotational gradient passed", c.label);
        assert!(!agrees(c.trans.map(|v| -v), c.fd_trans), "{}: negated translational gradient passed", c.label);
        // So must a gradient turned by 90° about n (e.g. v_k at φ instead of φ + π/2).
        assert!(!agrees([c.rot[1], -c.rot[0]], c.fd_rot), "{}: rotational gradient turned 90° passed", c.label);
    }
    assert!(failures.is_empty(), "gradients disagree with finite differences: {failures:#?}");
}

#[test]
fn gradients_match_finite_differences_without_occluder() {
    run(false);
}

#[test]
fn gradients_match_finite_differences_with_occluder() {
    run(true);
}

#[test]
fn ring_mean_tangent_matches_numeric_mean() {
    let m = 13;
    for j in [0, 5, 12] {
        let steps = 200_000;
        let mean: f64 = (0..steps)
            .map(|i| {
                let s = (j as f64 + (i as f64 + 0.5) / steps as f64) / m as f64;
                (s / (1.0 - s)).sqrt()
            })
            .sum::<f64>()
            / steps as f64;
        let t = ring_mean_tangent(j, m) as f64;
        assert!((t - mean).abs() < 2e-3 * mean.max(1.0), "ring {j}: {t} vs {mean}");
    }
}

/// Bent normals (§1.1): a receiver at the origin whose shading normal is +z but whose geometric
/// normal is tilted 30° towards +x, so the low strata towards −x leave below the geometric
/// surface. There a white wall (x = −1, facing +x, z up to 1.5) straddles the geometric
/// horizon under a constant white sky, above a black floor. The below-surface strata must not
/// count as misses in the radius, and ∇_t must match central differences of the brute-force E
/// (translation moves P with the same normals; the below-surface region does not move).
#[test]
fn bent_normals_keep_the_radius_and_the_translational_gradient() {
    let big = 400.0;
    let wall = parallelogram(Vec3::new(-1.0, -1.5, -0.01), Vec3::new(0.0, 0.0, 1.51), Vec3::new(0.0, 3.0, 0.0));
    let desc = SceneDescription {
        materials: vec![Material::matte(Vec3::ZERO), Material::matte(Vec3::splat(0.8))],
        shapes: vec![
            rect(-big, big, -big, big, -0.01),
            Shape { geometry: Geometry::Triangles(wall), material: 1, emission: None, alpha: None },
        ],
        lights: vec![LightDesc::Infinite { radiance: Vec3::ONE }],
        ..Default::default()
    };
    let device = Device::new("").expect("embree device");
    let world = World::build(&device, &desc, 64, 64).expect("world");
    let n = Vec3::Z;
    let g = rotate(n, Vec3::Y, 30f32.to_radians());
    let bent = |p: Vec3| SurfaceHit { geometric_normal: g, ..receiver(p, n) };
    let rays = BRUTE_RAYS / 2;
    let e = |p: Vec3| irradiance(&gather_at(&world, &bent(p), Hemisphere::Stratified, rays, 1, KEY)).x as f64;
    let mut failures = Vec::new();
    for p in [Vec3::ZERO, Vec3::new(0.3, 0.4, 0.0)] {
        for adaptive in [0, rays / 2] {
            let s = gather_adaptive_at(&world, &bent(p), Hemisphere::Stratified, rays, adaptive, 1, KEY);
            // Radius: the harmonic mean over the strata above the geometric surface only.
            let above: Vec<usize> = (0..s.len()).filter(|&i| s.direction[i].dot(g) > 0.0).collect();
            assert!(above.len() < s.len() * 95 / 100, "the tilt must put strata below the surface");
            let f = |i: usize| s.above_fraction[i] as f64;
            let inv: f64 = (0..s.len()).map(|i| f(i) * s.inv_distance[i] as f64).sum();
            let expected = (0..s.len()).map(f).sum::<f64>() / inv;
            if adaptive == 0 {
                assert_eq!((0..s.len()).map(f).sum::<f64>(), above.len() as f64);
            }
            let r = harmonic_mean_distance(&s) as f64;
            let as_misses = s.len() as f64 / inv;
            println!("P={p} adaptive={adaptive}: R {r:.4} (above-surface harmonic mean {expected:.4}, as misses {as_misses:.4})");
            assert!((r - expected).abs() < 1e-3 * expected, "radius {r} vs {expected}");
            // ∇_t against central differences of E (same jitter at ±h).
            let gt = translational_gradient(&s)[0];
            let mut fd = [0.0; 2];
            for (i, axis) in [Vec3::X, Vec3::Y].into_iter().enumerate() {
                fd[i] = (e(p + axis * H_T) - e(p - axis * H_T)) / (2.0 * H_T as f64);
            }
            let gt = [gt.x as f64, gt.y as f64];
            // The former treatment (below-surface strata as misses) must fail the same check.
            let mut misses = s.clone();
            misses.above_fraction.iter_mut().for_each(|f| *f = 1.0);
            let gm = translational_gradient(&misses)[0];
            let gm = [gm.x as f64, gm.y as f64];
            println!(
                "  trans ({:+.5}, {:+.5}) FD ({:+.5}, {:+.5}) err {:.2}%; as misses ({:+.5}, {:+.5}) err {:.1}%",
                gt[0],
                gt[1],
                fd[0],
                fd[1],
                100.0 * relative_error(gt, fd),
                gm[0],
                gm[1],
                100.0 * relative_error(gm, fd)
            );
            if !agrees(gt, fd) {
                failures.push(format!("P={p} adaptive={adaptive}: translational"));
            }
            assert!(!agrees(gm, fd), "P={p}: below-surface strata as misses passed");
        }
    }
    assert!(failures.is_empty(), "gradients disagree with finite differences: {failures:#?}");
}

// ---- Hessian error control (§3.7): a receiver under a ceiling with a step in radiance ----

/// A synthetic gather at (x0, 0, 0), normal +z, under a ceiling at height `h` whose radiance is
/// 1 for x > 0 and 0 elsewhere (traced analytically, no Embree).
fn step_gather(x0: f32, h: f32, rays: u32) -> GatherSamples {
    use irrgrad::cache::gather::{GatherPlan, StratumResult};
    let plan = GatherPlan::new(Vec3::Z, Hemisphere::Stratified, rays, KEY);
    let first = (0..plan.count())
        .map(|i| {
            let (w, _) = plan.direction(i);
            let t = h / w.z;
            let radiance = if x0 + t * w.x > 0.0 { Vec3::ONE } else { Vec3::ZERO };
            StratumResult { radiance, inv_distance: 1.0 / t, direction: w, rays: 1, below_surface: false }
        })
        .collect();
    plan.assemble(first, &[])
}

/// ∂²E/∂x² / E under the step: E = π/2 (1 + x/√(x² + h²)), E'' = −(π/2)·3xh²/(x² + h²)^{5/2}.
fn step_relative_hessian(x: f64, h: f64) -> f64 {
    let q = x * x + h * h;
    let e = 0.5 * (1.0 + x / q.sqrt());
    let e2 = -0.5 * 3.0 * x * h * h / q.powf(2.5);
    e2 / e
}

/// The Hessian in world axes (x, y) from the gather-frame components.
fn world_hessian(s: &GatherSamples, h: [f64; 3]) -> [f64; 3] {
    let (fs, ft) = (s.frame_s.as_dvec3(), s.frame_t.as_dvec3());
    let m = |a: glam::DVec3, b: glam::DVec3| {
        let (a1, a2, b1, b2) = (a.dot(fs), a.dot(ft), b.dot(fs), b.dot(ft));
        a1 * b1 * h[0] + (a1 * b2 + a2 * b1) * h[1] + a2 * b2 * h[2]
    };
    let (x, y) = (glam::DVec3::X, glam::DVec3::Y);
    [m(x, x), m(x, y), m(y, y)]
}

#[test]
fn hessian_matches_the_analytic_step_and_scales_with_the_distance() {
    use irrgrad::cache::hessian::{ellipse, relative_hessian};
    for x_over_h in [0.5f32, -0.5] {
        let mut radii = Vec::new();
        for h in [0.5f32, 1.0, 2.0] {
            let s = step_gather(x_over_h * h, h, 16384);
            let hess = relative_hessian(&s);
            let [hxx, hxy, hyy] = world_hessian(&s, hess);
            // The estimate is relative to the normalised values 0.99·Y/Ȳ + 0.01.
            let exact = 0.99 * step_relative_hessian((x_over_h * h) as f64, h as f64);
            assert!((hxx - exact).abs() < 0.15 * exact.abs(), "x/h {x_over_h}, h {h}: H_xx {hxx} vs {exact}");
            assert!(hyy.abs() < 0.1 * exact.abs() && hxy.abs() < 0.1 * exact.abs(), "H_xy {hxy}, H_yy {hyy}");
            let e = ellipse(hess, s.frame_s, s.frame_t);
            // Elongated along the step (y), the minor radius √(2/|H_xx|) across it.
            assert!(e.axis.y.abs() > 0.99, "major axis {} not along the step", e.axis);
            assert!(e.major > 3.0 * e.minor, "not elongated: {} vs {}", e.major, e.minor);
            let minor = (2.0 / exact.abs()).sqrt() as f32;
            assert!((e.minor - minor).abs() < 0.1 * minor, "minor radius {} vs {minor}", e.minor);
            radii.push(e.minor / h);
        }
        // Same directions at every scale, distances scaled: the radius scales with h exactly.
        for r in &radii[1..] {
            assert!((r / radii[0] - 1.0).abs() < 1e-3, "radius/h {radii:?} depends on h");
        }
    }
}

#[test]
fn hessian_of_a_uniform_environment_is_zero_and_a_flipped_step_changes_sign() {
    use irrgrad::cache::hessian::relative_hessian;
    // Uniform ceiling: no curvature at all.
    let mut s = step_gather(0.5, 1.0, 4096);
    s.radiance.iter_mut().for_each(|l| *l = Vec3::ONE);
    let [a, b, c] = relative_hessian(&s);
    assert!(a.abs() < 1e-6 && b.abs() < 1e-6 && c.abs() < 1e-6, "uniform: {a} {b} {c}");
    // Bright side and dark side of the step curve opposite ways.
    let bright = world_hessian(&step_gather(0.5, 1.0, 4096), relative_hessian(&step_gather(0.5, 1.0, 4096)))[0];
    let dark = world_hessian(&step_gather(-0.5, 1.0, 4096), relative_hessian(&step_gather(-0.5, 1.0, 4096)))[0];
    assert!(bright < 0.0 && dark > 0.0, "signs: bright {bright}, dark {dark}");
}

#[test]
fn exact_hessian_derivatives_match_finite_differences_of_the_mesh() {
    use irrgrad::cache::hessian::{relative_hessian, relative_hessian_numeric};
    for (x, h) in [(0.5f32, 1.0f32), (-0.3, 0.7), (1.5, 2.0)] {
        let s = step_gather(x, h, 1024);
        let (exact, numeric) = (relative_hessian(&s), relative_hessian_numeric(&s));
        let scale = numeric.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for i in 0..3 {
            assert!((exact[i] - numeric[i]).abs() < 1e-3 * scale, "{x} {h}: {exact:?} vs {numeric:?}");
        }
    }
}
