//! Checks shared by every stage's manifest section. Each returns the offending field's name (as
//! the stage's `validate()` reports it) and the reason, which the manifest loader turns into
//! `file:line: field `section.key`: reason`.

/// The result of a parameter check: `Err((field, reason))`.
pub type Check = Result<(), (&'static str, String)>;

/// A range a check holds a field to, as recorded for the manifest reference ([`record_bounds`]):
/// `field` relative to its section until the loader names the section ([`tag_recorded`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Bound {
    pub field: String,
    pub lo: f64,
    pub hi: f64,
    /// Whether `lo` itself is refused (`positive`: > 0).
    pub lo_open: bool,
    pub unit: String,
    pub tagged: bool,
}

thread_local! {
    static RECORDED: std::cell::RefCell<Option<Vec<Bound>>> = const { std::cell::RefCell::new(None) };
}

fn note(field: &str, lo: f64, hi: f64, lo_open: bool, unit: &str) {
    RECORDED.with(|r| {
        if let Some(v) = r.borrow_mut().as_mut() {
            let b = Bound { field: field.into(), lo, hi, lo_open, unit: unit.into(), tagged: false };
            v.push(b);
        }
    });
}

/// Runs `f` and returns, beside its result, every range the checks it made held a field to
/// (on this thread) — the ranges `docs/manifest.md` shows are the code's own.
pub fn record_bounds<R>(f: impl FnOnce() -> R) -> (R, Vec<Bound>) {
    RECORDED.with(|r| *r.borrow_mut() = Some(Vec::new()));
    let out = f();
    let got = RECORDED.with(|r| r.borrow_mut().take()).unwrap_or_default();
    (out, got)
}

/// Runs a nested table's checks (`pattern` in `[path_tracker]`): the fields they record are
/// that table's (`pattern.pitch`), as their errors are named.
pub fn scoped<R>(table: &str, f: impl FnOnce() -> R) -> R {
    let start = RECORDED.with(|r| r.borrow().as_ref().map_or(0, Vec::len));
    let out = f();
    RECORDED.with(|r| {
        for b in r.borrow_mut().iter_mut().flatten().skip(start).filter(|b| !b.tagged) {
            b.field = format!("{table}.{}", b.field);
        }
    });
    out
}

/// The fields recorded since the last call belong to `section` (`sensor`, `sim`): called where a
/// section's checks are turned into the manifest's errors.
pub fn tag_recorded(section: &str) {
    RECORDED.with(|r| {
        for b in r.borrow_mut().iter_mut().flatten().filter(|b| !b.tagged) {
            b.field = if b.field.is_empty() { section.to_string() } else { format!("{section}.{}", b.field) };
            b.tagged = true;
        }
    });
}

/// 1.0: the serde default of a key that is a factor or a share (`#[serde(default = "cabwipe_params::one")]`).
pub fn one() -> f64 {
    1.0
}

/// `v` must be finite and greater than zero.
pub fn positive(name: &'static str, v: f64) -> Check {
    note(name, 0.0, f64::INFINITY, true, "");
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err((name, format!("must be positive, got {v}")))
    }
}

/// `v` must be finite and zero or greater.
pub fn non_negative(name: &'static str, v: f64) -> Check {
    note(name, 0.0, f64::INFINITY, false, "");
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err((name, format!("must be zero or positive, got {v}")))
    }
}

/// `v` must be finite and in `[lo, hi]` (`unit` names its unit in the message).
pub fn within(name: &'static str, v: f64, lo: f64, hi: f64, unit: &str) -> Check {
    note(name, lo, hi, false, unit);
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
