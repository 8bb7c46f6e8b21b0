//! Checks shared by every stage's manifest section. Each returns the offending field's name (as
//! the stage's `validate()` reports it) and the reason, which the manifest loader turns into
//! `file:line: field `section.key`: reason`.

/// The result of a parameter check: `Err((field, reason))`.
pub type Check = Result<(), (&'static str, String)>;

/// `v` must be finite and greater than zero.
pub fn positive(name: &'static str, v: f64) -> Check {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err((name, format!("must be positive, got {v}")))
    }
}

/// `v` must be finite and zero or greater.
pub fn non_negative(name: &'static str, v: f64) -> Check {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err((name, format!("must be zero or positive, got {v}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_field_and_reject_nan_and_infinity() {
        assert!(positive("a", 1e-9).is_ok());
        assert_eq!(positive("a", 0.0).unwrap_err().0, "a");
        assert!(positive("a", f64::NAN).is_err() && positive("a", f64::INFINITY).is_err());
        assert!(non_negative("b", 0.0).is_ok());
        assert_eq!(non_negative("b", -1.0).unwrap_err(), ("b", "must be zero or positive, got -1".to_string()));
        assert!(non_negative("b", f64::NAN).is_err());
    }
}
