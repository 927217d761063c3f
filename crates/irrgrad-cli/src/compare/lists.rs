//! The comma-separated list flags of `compare` (`--orders`, `--gradients`, `--error`), parsed
//! in the library so the CLI and tests share the one-line error messages.
use super::CompareError as Error;
use irrgrad::cache::order::OrderKind;
use irrgrad::cache::Gradients;
use irrgrad_math::settings::Choice;

fn split_list<'a>(flag: &str, list: &'a str) -> Result<Vec<&'a str>, Error> {
    let items: Vec<&str> = list.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    if items.is_empty() {
        return Err(Error::Usage(format!("{flag}: empty list")));
    }
    Ok(items)
}

/// Parses a comma-separated list of names (case-insensitive, duplicates dropped).
pub fn parse_names<T: Choice>(flag: &str, list: &str) -> Result<Vec<T>, Error> {
    let mut out: Vec<T> = Vec::new();
    for item in split_list(flag, list)? {
        let v = T::from_name(item).ok_or_else(|| {
            Error::Usage(format!("{flag}: unknown value \"{item}\" (expected one of {})", T::NAMES.join(", ")))
        })?;
        if !out.contains(&v) {
            out.push(v);
        }
    }
    Ok(out)
}

/// Parses `--orders`, e.g. `scanline,psr`.
pub fn parse_orders(list: &str) -> Result<Vec<OrderKind>, Error> {
    parse_names("--orders", list)
}

/// Parses `--gradients`, e.g. `none,both`.
pub fn parse_gradients(list: &str) -> Result<Vec<Gradients>, Error> {
    parse_names("--gradients", list)
}

/// Parses `--error`, e.g. `0.1,0.2`: thresholds in (0, 10], duplicates dropped.
pub fn parse_errors(list: &str) -> Result<Vec<f32>, Error> {
    let mut out: Vec<f32> = Vec::new();
    for item in split_list("--error", list)? {
        let a: f32 = item.parse().map_err(|_| Error::Usage(format!("--error: \"{item}\" is not a number")))?;
        if !(a > 0.0 && a <= 10.0) {
            return Err(Error::Usage(format!("--error: threshold must be in (0, 10], got {item}")));
        }
        if !out.contains(&a) {
            out.push(a);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_parse_and_reject() {
        assert_eq!(parse_gradients("none, BOTH,none").unwrap(), vec![Gradients::None, Gradients::Both]);
        assert_eq!(parse_errors("0.1,0.2").unwrap(), vec![0.1, 0.2]);
        assert!(parse_orders("scanline").is_ok());
        for bad in
            [parse_orders("zigzag").err(), parse_orders(" , ").err(), parse_errors("0").err(), parse_errors("x").err()]
        {
            let msg = bad.expect("must fail").to_string();
            assert!(!msg.contains('\n') && msg.starts_with("--"), "{msg}");
        }
    }
}
