//! Error of EXR images against a reference:
//! `image_error [--layer NAME] REF.exr[,REF2.exr] IMAGE.exr...` (`--layer indirect` compares
//! that AOV layer instead of the image).
//!
//! With two reference halves (renders with different seeds) the reference is their mean, and
//! the line `reference` estimates its own error: the halves differ by twice the noise of their
//! mean, so relMSE(A, B)/4 is the mean's relMSE, and MARE(A, B)/2 estimates its MARE (Gaussian noise).
use irrgrad::film::Film;
use irrgrad_math::metrics::compare;

fn read(path: &str, layer: Option<&str>) -> Vec<glam::Vec3> {
    let film = Film::read_exr(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{path}: {e}"));
    match layer {
        None => film.pixels,
        Some(name) => film.rgb_layer(name).unwrap_or_else(|| panic!("{path}: no layer {name}")).to_vec(),
    }
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let layer = match args.iter().position(|a| a == "--layer") {
        Some(i) if i + 1 < args.len() => Some(args.drain(i..i + 2).nth(1).unwrap_or_default()),
        _ => None,
    };
    let layer = layer.as_deref();
    let Some((reference, images)) = args.split_first() else {
        eprintln!("usage: image_error REF.exr[,REF2.exr] IMAGE.exr...");
        std::process::exit(2);
    };
    let halves: Vec<Vec<glam::Vec3>> = reference.split(',').map(|p| read(p, layer)).collect();
    let mut pixels = halves[0].clone();
    if let [a, b] = &halves[..] {
        pixels = a.iter().zip(b).map(|(x, y)| (*x + *y) * 0.5).collect();
        let e = compare(a, b, None);
        println!(
            "{:<48} mare ≈ {:.5}  rel_mse {:.6}",
            "reference (mean of halves), estimated",
            e.mean_abs_rel / 2.0,
            e.rel_mse / 4.0
        );
    }
    for path in images {
        let e = compare(&read(path, layer), &pixels, None);
        println!("{path:<48} mare {:.5}  rel_mse {:.6}", e.mean_abs_rel, e.rel_mse);
    }
}
