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

/// `v` must be finite and in `[lo, hi]` (`unit` names its unit in the message).
pub fn within(name: &'static str, v: f64, lo: f64, hi: f64, unit: &str) -> Check {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err((name, format!("must be in [{lo}, {hi}] {unit}, got {v}").trim_end().to_string()))
    }
}

/// Every value of `v` must be finite.
pub fn finite(name: &'static str, v: &[f64]) -> Check {
    match v.iter().find(|x| !x.is_finite()) {
        None => Ok(()),
        Some(x) => Err((name, format!("must be finite, got {x}"))),
    }
}

/// An absolute ROS 2 topic name as rcl accepts one (`/a/b`: letters, digits and `_`, no empty,
/// doubled or digit-led part, no `__`); `what` names an example for the message.
pub fn ros2_topic(name: &'static str, t: &str, what: &str) -> Check {
    let ok = t.starts_with('/')
        && !t.ends_with('/')
        && !t.contains("__")
        && t[1..].split('/').all(|p| {
            !p.is_empty()
                && !p.starts_with(|c: char| c.is_ascii_digit())
                && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        });
    if ok {
        Ok(())
    } else {
        Err((name, format!("`{t}`: an absolute ROS 2 topic name such as {what} (letters, digits, _)")))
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
        assert!(within("c", 5.0, 1.0, 10.0, "Hz").is_ok());
        assert_eq!(
            within("c", 1e-6, 1.0, 10.0, "Hz").unwrap_err(),
            ("c", "must be in [1, 10] Hz, got 0.000001".into())
        );
        assert!(within("c", f64::NAN, 1.0, 10.0, "").is_err() && within("c", 1e308, 1.0, 10.0, "").is_err());
        assert_eq!(finite("d", &[1.0, f64::INFINITY]).unwrap_err().0, "d");
    }

    #[test]
    fn ros2_topics_as_rcl_takes_them() {
        for ok in ["/joint_states", "/forward_velocity_controller/commands", "/a_1/b"] {
            assert_eq!(super::ros2_topic("t", ok, "/x"), Ok(()), "{ok}");
        }
        for bad in ["joint_states", "/a/", "//a", "/a__b", "/1a", "/a b", "/"] {
            assert!(super::ros2_topic("t", bad, "/x").is_err(), "{bad}");
        }
    }
}
