//! Finds Debian's Embree (4 preferred, else 3), generates bindings from the *installed* header
//! with bindgen, links the library and emits `cfg(embree3)` or `cfg(embree4)`.
//!
//! `EMBREE_DIR` (with `include/` and `lib/`) overrides the search in `/usr`.
use std::path::PathBuf;

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    println!("cargo::error={msg}");
    std::process::exit(1);
}

fn main() {
    println!("cargo::rustc-check-cfg=cfg(embree4)");
    println!("cargo::rustc-check-cfg=cfg(embree3)");
    println!("cargo:rerun-if-env-changed=EMBREE_DIR");
    println!("cargo:rerun-if-changed=build.rs");

    let (include, lib_dir) = match std::env::var_os("EMBREE_DIR") {
        Some(dir) => {
            let dir = PathBuf::from(dir);
            (dir.join("include"), Some(dir.join("lib")))
        }
        None => (PathBuf::from("/usr/include"), None),
    };
    let (header, lib, cfg) = if include.join("embree4/rtcore.h").exists() {
        (include.join("embree4/rtcore.h"), "embree4", "embree4")
    } else if include.join("embree3/rtcore.h").exists() {
        (include.join("embree3/rtcore.h"), "embree3", "embree3")
    } else {
        fail(&format!(
            "Embree not found (no embree4/rtcore.h or embree3/rtcore.h in {}): \
             run `apt-get install libembree-dev libclang-dev` or set EMBREE_DIR",
            include.display()
        ));
    };
    println!("cargo:rerun-if-changed={}", header.display());
    if let Some(dir) = &lib_dir {
        println!("cargo:rustc-link-search=native={}", dir.display());
    }
    println!("cargo:rustc-link-lib={lib}");
    println!("cargo:rustc-cfg={cfg}");

    // bindgen panics when libclang cannot be loaded; turn that into one line.
    let generated = std::panic::catch_unwind(|| {
        bindgen::Builder::default()
            .header(header.to_str().expect("utf-8 path"))
            .clang_arg(format!("-I{}", include.display()))
            .allowlist_function("rtc.*")
            .allowlist_type("RTC.*")
            .allowlist_var("RTC.*")
            .prepend_enum_name(false)
            .derive_default(true)
            .layout_tests(true)
            .generate()
    });
    let bindings = match generated {
        Ok(Ok(b)) => b,
        Ok(Err(e)) => fail(&format!("bindgen failed on {}: {e}", header.display())),
        Err(_) => fail("libclang not found: run `apt-get install libclang-dev`"),
    };
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR")).join("embree_bindings.rs");
    bindings.write_to_file(&out).unwrap_or_else(|e| fail(&format!("cannot write bindings: {e}")));
}
