//! The Sobol sampler's point: lower error than independent numbers at the same samples per
//! pixel, on the write-up scene (path tracer, one bounce, against a Sobol reference with its
//! own seed). Measured here: relMSE 0.083 vs 0.106 at 64 spp, 24² (one realisation: the ratio
//! moves by ±0.1 with the scramble, hence the loose bound; `sampler.rs`'s unit tests check the
//! convergence rate on an analytic integrand); the full figures are in the README (sampling).
#[path = "../../irrgrad/tests/common/mod.rs"]
mod common;
use irrgrad_cli::bench::{sampler_bench, SamplerBench};

#[test]
fn sobol_has_lower_error_than_independent_numbers_at_equal_samples() {
    // The lab's scenes are the repository's (the tests run in the crate's folder).
    irrgrad_cli::dirs::init(irrgrad_cli::dirs::Dirs::at(&common::repo_root())).unwrap();
    let b = SamplerBench { size: 24, spp: 64, reference_spp: 1024, threads: 2 };
    let rows = sampler_bench(&b, None).unwrap();
    let value = |name: &str| rows.iter().find(|r| r.metric == name).unwrap_or_else(|| panic!("no row {name}")).value;
    let rel_mse = |arm: &str| value(&format!("sampler/{arm}spp_rel_mse"));
    let (independent, sobol, four_times) = (rel_mse("independent_64"), rel_mse("sobol_64"), rel_mse("independent_256"));
    eprintln!("relMSE: independent {independent}, sobol {sobol}, independent×4 {four_times}");
    assert!(sobol < 0.9 * independent, "Sobol relMSE {sobol} vs independent {independent} at 64 spp");
    // Sanity of the yardstick: four times the samples cut independent noise about four times.
    assert!(four_times < 0.4 * independent, "independent relMSE {four_times} at 256 spp vs {independent} at 64");
    assert!(value("sampler/sobol_64spp_mare") < value("sampler/independent_64spp_mare"));
}
