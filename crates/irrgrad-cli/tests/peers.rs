//! The peers' scene files match irrgrad's: POV-Ray and Radiance renders of the write-up scene,
//! and POV-Ray's of the Cornell box, at 64² have the brute-force reference's mean luminance
//! (within 3 %) and a small masked error.
//! A peer that is not installed is skipped with a line on the terminal (written past the test
//! harness's capture, so `cargo test` shows it); with `IRRGRAD_REQUIRE_PEERS=1` (as `.ci/run`
//! sets, after installing both) a missing peer fails the test instead.
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use irrgrad::embree::Device;
use irrgrad::integrator::brute_force::BruteForceIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::world::World;
use irrgrad_cli::peers::{self, Peer};
use std::io::Write as _;

const SIZE: u32 = 64;

/// A brute-force one-bounce reference of `scenes/<scene>` at 64² and the pixels it grades (away
/// from edges).
fn reference_of(scene: &str) -> (Vec<glam::Vec3>, Vec<bool>) {
    // The lab's scenes are the repository's (the tests run in the crate's folder).
    irrgrad_cli::dirs::init(irrgrad_cli::dirs::Dirs::at(&common::repo_root())).unwrap();
    let device = Device::new("").unwrap();
    let desc = irrgrad::scene::load(&irrgrad_cli::dirs::scene(scene)).unwrap();
    let world = World::build(&device, &desc, SIZE, SIZE).unwrap();
    let opts = RenderOptions { spp: 1, threads: 2, aov: true, ..Default::default() };
    let reference = BruteForceIntegrator { rays: 1024, bounces: 1, batch: 0 }.render(&world, &opts).unwrap().film;
    let direct = reference.rgb_layer("direct").unwrap();
    let keep =
        peers::edge_mask(direct, Some(&peers::geometry_buffer(&world)), SIZE, SIZE, &peers::light_pixels(&world));
    let kept = keep.iter().filter(|k| **k).count();
    assert!(kept > (SIZE * SIZE / 16) as usize, "{scene}: the mask keeps {kept} pixels");
    (reference.pixels, keep)
}

/// `run` (`None`: the peer is not installed) has the reference's mean luminance within 3 % and a
/// masked error below `max_error`; a missing peer is a line on the terminal, or a failure with
/// `IRRGRAD_REQUIRE_PEERS`.
fn check_units(
    test: &str,
    peer: Peer,
    run: Option<Result<peers::PeerRun, peers::PeerError>>,
    (reference, keep): &(Vec<glam::Vec3>, Vec<bool>),
    max_error: f64,
) {
    let Some(run) = run else {
        let line = format!("skipped: {} is not installed ({})", peer.name(), peer.install_hint());
        assert!(std::env::var_os("IRRGRAD_REQUIRE_PEERS").is_none(), "IRRGRAD_REQUIRE_PEERS is set: {line}");
        // Straight to the terminal: the harness captures eprintln! of passing tests.
        let _ = writeln!(std::io::stderr(), "{test}: {line}");
        return;
    };
    let run = run.unwrap_or_else(|e| panic!("{}: {e}", peer.name()));
    let ratio = peers::luminance_ratio(&run.pixels, reference, keep);
    let error = peers::luminance_mare(&run.pixels, reference, keep);
    assert!((ratio - 1.0).abs() < 0.03, "{test}: {}: mean luminance {ratio} of the reference's", peer.name());
    assert!(error < max_error, "{test}: {}: masked luminance error {error}", peer.name());
    assert!(run.records.is_some_and(|r| r > 0), "{test}: {}: no record count", peer.name());
}

#[test]
fn peers_render_the_write_up_scene_in_the_same_units() {
    let graded = reference_of("writeup.pbrt");
    let dir = tempfile::tempdir().unwrap();
    for peer in Peer::ALL {
        let run = match peer {
            Peer::PovRay => {
                peers::find_povray().map(|p| peers::run_povray(&p, "writeup.pov", SIZE, 2, dir.path(), true))
            }
            Peer::Radiance => peers::find_radiance().map(|t| peers::run_radiance(&t, SIZE, dir.path(), true)),
        };
        check_units("peers_render_the_write_up_scene_in_the_same_units", peer, run, &graded, 0.12);
    }
}

/// POV-Ray's Cornell box: the area light's units, its cosine (a spotlight's `tightness 1`) and
/// the handedness (red wall on the left: mirrored, the walls' colours would not match).
#[test]
fn povray_renders_the_cornell_box_in_the_same_units() {
    let graded = reference_of("cornell-box.pbrt");
    let dir = tempfile::tempdir().unwrap();
    let run = peers::find_povray().map(|p| peers::run_povray(&p, "cornell-box.pov", SIZE, 2, dir.path(), true));
    check_units("povray_renders_the_cornell_box_in_the_same_units", Peer::PovRay, run, &graded, 0.15);
}
