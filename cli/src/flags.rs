//! The parsers of flag values that several commands share.

/// `--set NAME=VALUE` → `(NAME, VALUE)`.
pub fn parse_assignment(text: &str) -> Result<(String, f64), String> {
    let Some((name, value)) = text.split_once('=') else {
        return Err(format!("expected NAME=VALUE, got `{text}`"));
    };
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("expected NAME=VALUE, got `{text}` (no name)"));
    }
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a number (in `{text}`)", value.trim()))?;
    Ok((name.to_owned(), value))
}

/// `LO,HI` into `[LO, HI]`, for `--keep-step` (the bounds are checked with the run's other
/// options).
pub fn parse_range(text: &str) -> Result<[f64; 2], String> {
    parse_pair(text, "LO,HI")
}

/// `F,J` into `[F, J]`, for `--costs` (checked with the run's other options).
pub fn parse_costs(text: &str) -> Result<[f64; 2], String> {
    parse_pair(text, "F,J")
}

/// Two numbers separated by a comma, in the `form` the error message names.
fn parse_pair(text: &str, form: &str) -> Result<[f64; 2], String> {
    let number = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{}` is not a number (in `{text}`)", s.trim()))
    };
    match text.split_once(',') {
        Some((a, b)) => Ok([number(a)?, number(b)?]),
        None => Err(format!("expected {form}, got `{text}`")),
    }
}

/// Checks `--rtol`: a positive number no smaller than [`mbd_runtime::MIN_RTOL`], which the
/// error explains (the unknowns' own rounding errors would exceed such a tolerance).
pub fn check_rtol(rtol: f64) -> Result<(), String> {
    if !(rtol > 0.0 && rtol.is_finite()) {
        return Err(format!("--rtol must be positive, got {rtol}"));
    }
    if rtol < mbd_runtime::MIN_RTOL {
        return Err(format!(
            "--rtol {rtol:e} asks for more than double precision can give: an unknown is \
             computed to a few ulps of its value at best, and a relative tolerance below \
             about a hundred ulps, {:.1e} (100 ε), is beneath the rounding errors of the \
             unknowns themselves, so the steps would shrink until the run fails; use --rtol \
             {:.1e} or more",
            mbd_runtime::MIN_RTOL,
            mbd_runtime::MIN_RTOL
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments_parse_or_say_why_not() {
        assert_eq!(parse_assignment("k=2e5"), Ok(("k".into(), 2e5)));
        assert_eq!(parse_assignment(" m = -1 "), Ok(("m".into(), -1.0)));
        assert!(parse_assignment("k").is_err_and(|e| e.contains("NAME=VALUE")));
        assert!(parse_assignment("=1").is_err());
        assert!(parse_assignment("k=abc").is_err_and(|e| e.contains("not a number")));
    }
}
