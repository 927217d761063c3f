//! Error of EXR images against a reference: `image_error REF.exr[,REF2.exr] IMAGE.exr...`.
//!
//! With two reference halves (renders with different seeds) the reference is their mean, and
//! the line `reference` estimates its own error: the halves differ by twice the noise of their
//! mean, so relMSE(A, B)/4 is the mean's relMSE, and MARE(A, B)/2 estimates its MARE (Gaussian noise).
use irrgrad::film::Film;
use irrgrad::metrics::compare;

fn read(path: &str) -> Film {
    Film::read_exr(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some((reference, images)) = args.split_first() else {
        eprintln!("usage: image_error REF.exr[,REF2.exr] IMAGE.exr...");
        std::process::exit(2);
    };
    let halves: Vec<Film> = reference.split(',').map(read).collect();
    let mut pixels = halves[0].pixels.clone();
    if let [a, b] = &halves[..] {
        pixels = a.pixels.iter().zip(&b.pixels).map(|(x, y)| (*x + *y) * 0.5).collect();
        let e = compare(&a.pixels, &b.pixels, None);
        println!(
            "{:<48} mare ≈ {:.5}  rel_mse {:.6}",
            "reference (mean of halves), estimated",
            e.mean_abs_rel / 2.0,
            e.rel_mse / 4.0
        );
    }
    for path in images {
        let e = compare(&read(path).pixels, &pixels, None);
        println!("{path:<48} mare {:.5}  rel_mse {:.6}", e.mean_abs_rel, e.rel_mse);
    }
}
