//! Which of Embree's compiled code paths (instruction sets) a device runs, pinned explicitly.
//!
//! Embree ships one set of kernels per instruction set and picks the widest the CPU offers. The
//! kernels round differently (the AVX2 and AVX-512 ones use fused multiply-adds, the SSE ones do
//! not), so hit distances, barycentrics and normals differ in their last bits between machines, and
//! through the irradiance cache's record placement those bits reach many pixels
//! (`docs/portability.md`). Every device irrgrad creates therefore names its code path with
//! `isa=…`: the native one unless the user's configuration asks for another, and the choice is
//! recorded wherever bit-identity is promised (stats, the EXR's `irrgrad.render`, cache files,
//! farm plans and parts).
use super::EmbreeError;

/// The environment variable whose value is appended to every Embree device configuration.
pub const CONFIG_ENV: &str = "IRRGRAD_EMBREE_CONFIG";

/// One of the instruction sets Debian's Embree (3.13 and 4.3) has kernels for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Isa {
    Sse2,
    Sse42,
    Avx,
    Avx2,
    Avx512,
}

impl Isa {
    /// Every code path, narrowest first.
    pub const ALL: [Isa; 5] = [Isa::Sse2, Isa::Sse42, Isa::Avx, Isa::Avx2, Isa::Avx512];

    /// The spelling of Embree's `isa=` option (accepted by Embree 3 and 4).
    pub fn name(self) -> &'static str {
        match self {
            Isa::Sse2 => "sse2",
            Isa::Sse42 => "sse4.2",
            Isa::Avx => "avx",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// Parses Embree's spellings (case-insensitive; `avx512skx` is Embree 3's older name).
    pub fn from_name(name: &str) -> Option<Isa> {
        match name.to_ascii_lowercase().as_str() {
            "sse2" => Some(Isa::Sse2),
            "sse4.2" | "sse42" => Some(Isa::Sse42),
            "avx" => Some(Isa::Avx),
            "avx2" => Some(Isa::Avx2),
            "avx512" | "avx512skx" => Some(Isa::Avx512),
            _ => None,
        }
    }

    /// A small stable number for binary formats (cache files).
    pub fn code(self) -> u8 {
        match self {
            Isa::Sse2 => 1,
            Isa::Sse42 => 2,
            Isa::Avx => 3,
            Isa::Avx2 => 4,
            Isa::Avx512 => 5,
        }
    }

    /// The inverse of [`Isa::code`] (its tests check the codes round-trip).
    #[cfg(test)]
    fn from_code(code: u8) -> Option<Isa> {
        Isa::ALL.into_iter().find(|isa| isa.code() == code)
    }

    /// Whether this CPU (and the OS, for the wide registers) can run the code path: the features
    /// Embree's own CPU check requires for it (`common/sys/sysinfo.h`).
    pub fn runs_here(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            let sse42 = has!("sse3") && has!("ssse3") && has!("sse4.1") && has!("sse4.2") && has!("popcnt");
            let avx = sse42 && has!("avx");
            let avx2 = avx
                && has!("f16c")
                && has!("rdrand")
                && has!("avx2")
                && has!("fma")
                && has!("bmi1")
                && has!("bmi2")
                && has!("lzcnt");
            let avx512 =
                avx2 && has!("avx512f") && has!("avx512dq") && has!("avx512cd") && has!("avx512bw") && has!("avx512vl");
            match self {
                Isa::Sse2 => true,
                Isa::Sse42 => sse42,
                Isa::Avx => avx,
                Isa::Avx2 => avx2,
                Isa::Avx512 => avx512,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    /// The widest code path this CPU runs (the one Embree picks when not told).
    pub fn native() -> Isa {
        Isa::ALL.into_iter().rev().find(|isa| isa.runs_here()).unwrap_or(Isa::Sse2)
    }
}

impl std::fmt::Display for Isa {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An Embree device configuration with its code path made explicit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceConfig {
    /// The code path every kernel and BVH builder of the device uses.
    pub isa: Isa,
    /// The widest code path the configuration allows (`max_isa=`), when it caps one.
    pub max_isa: Option<Isa>,
    /// The configuration's other `key=value` options, in order (e.g. `threads=1`).
    pub options: Vec<(String, String)>,
}

impl DeviceConfig {
    /// Resolves configuration texts applied in order (a later key overrides an earlier one):
    /// the code path is the last `isa=`, else the native one capped by `max_isa=`. A code path
    /// this CPU cannot run, or one above the cap, is an error (Embree would crash on it).
    pub fn resolve(texts: &[&str]) -> Result<DeviceConfig, EmbreeError> {
        let mut isa = None;
        let mut max_isa = None;
        let mut options: Vec<(String, String)> = Vec::new();
        for text in texts {
            for item in text.split(|c: char| c == ',' || c.is_whitespace()).filter(|s| !s.is_empty()) {
                let (key, value) = item.split_once('=').unwrap_or((item, "1"));
                let key = key.trim().to_ascii_lowercase();
                let parse_isa = |v: &str| {
                    Isa::from_name(v.trim()).ok_or_else(|| {
                        EmbreeError::Config(format!(
                            "unknown Embree code path {key}={v} (known: sse2, sse4.2, avx, avx2, avx512)"
                        ))
                    })
                };
                match key.as_str() {
                    "isa" => isa = Some(parse_isa(value)?),
                    "max_isa" => max_isa = Some(parse_isa(value)?),
                    _ => {
                        options.retain(|(k, _)| *k != key);
                        options.push((key, value.trim().to_string()));
                    }
                }
            }
        }
        let cap = |isa: Isa| max_isa.map_or(isa, |m| isa.min(m));
        let isa = match isa {
            Some(isa) => {
                if let Some(m) = max_isa.filter(|m| isa > *m) {
                    return Err(EmbreeError::Config(format!(
                        "Embree code path {isa} is above this configuration's max_isa={m}"
                    )));
                }
                if !isa.runs_here() {
                    return Err(EmbreeError::Config(format!(
                        "this CPU cannot run Embree's {isa} code path (widest here: {})",
                        Isa::native()
                    )));
                }
                isa
            }
            None => cap(Isa::native()),
        };
        Ok(DeviceConfig { isa, max_isa, options })
    }

    /// [`DeviceConfig::resolve`] of `base`, then [`CONFIG_ENV`], then `flag` (`--embree-config`).
    pub fn from_environment(base: &str, flag: Option<&str>) -> Result<DeviceConfig, EmbreeError> {
        let env = std::env::var(CONFIG_ENV).unwrap_or_default();
        DeviceConfig::resolve(&[base, &env, flag.unwrap_or("")])
    }

    /// The configuration text handed to `rtcNewDevice`; the code path comes last so that it wins.
    pub fn text(&self) -> String {
        let mut parts: Vec<String> = self.options.iter().map(|(k, v)| format!("{k}={v}")).collect();
        parts.push(format!("isa={}", self.isa));
        parts.join(",")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn later_options_override_earlier_and_the_code_path_comes_last() {
        let c = DeviceConfig::resolve(&["threads=2,verbose=0", "threads=1 isa=sse2"]).unwrap();
        assert_eq!(c.isa, Isa::Sse2);
        assert_eq!(c.text(), "verbose=0,threads=1,isa=sse2");
    }

    #[test]
    fn the_native_code_path_is_pinned_when_none_is_named() {
        let c = DeviceConfig::resolve(&[""]).unwrap();
        assert_eq!(c.isa, Isa::native());
        assert!(c.text().ends_with(&format!("isa={}", Isa::native())));
    }

    #[test]
    fn max_isa_caps_the_native_choice_and_refuses_a_wider_pin() {
        let c = DeviceConfig::resolve(&["max_isa=sse2"]).unwrap();
        assert_eq!(c.isa, Isa::Sse2);
        let err = DeviceConfig::resolve(&["max_isa=sse2", "isa=sse4.2"]).unwrap_err().to_string();
        assert!(err.contains("above this configuration's max_isa=sse2"), "{err}");
    }

    #[test]
    fn a_later_pin_overrides_an_earlier_code_path_and_keeps_other_options() {
        // A farm step: the node's configuration first, the plan's pinned one last.
        let step = DeviceConfig::resolve(&["threads=1,isa=sse4.2", "isa=sse2"]).unwrap();
        assert_eq!(step.isa, Isa::Sse2);
        assert_eq!(step.text(), "threads=1,isa=sse2");
    }

    #[test]
    fn unknown_code_paths_are_refused_by_name() {
        let err = DeviceConfig::resolve(&["isa=neon"]).unwrap_err().to_string();
        assert!(err.contains("isa=neon"), "{err}");
    }

    #[test]
    fn codes_round_trip() {
        for isa in Isa::ALL {
            assert_eq!(Isa::from_code(isa.code()), Some(isa));
            assert_eq!(Isa::from_name(isa.name()), Some(isa));
        }
        assert_eq!(Isa::from_code(0), None);
    }
}
