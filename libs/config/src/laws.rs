//! `[law.<name>]`: the settings that go with an admittance law on this robot. A Table I manifest
//! runs the tuned `damped` law and keeps the paper's gains in `[admittance]`; the damped law's
//! own settings (its gains, filter cut-offs, the tracker's gain, the sensor's filter — any
//! manifest key) live in `[law.damped.<section>]` and apply only while `admittance.law =
//! "damped"`. So `admittance.law = "paper"` is one key away and runs the paper's law with the
//! paper's gains, and `cabwipe tune` writes what it tuned back into the law's table.
//!
//! Order: a law's table is laid over the manifest, and `--set` over that (a `--set` always
//! wins, whichever law it picks).

use cabwipe_admittance::Law;
use serde::Deserialize;

/// The law `table` runs (`admittance.law`, default the paper's).
pub fn running_law(table: &toml::Table) -> Result<String, String> {
    match table.get("admittance").and_then(|a| a.get("law")) {
        None => Ok("paper".into()),
        Some(toml::Value::String(s)) => Ok(s.clone()),
        Some(v) => Err(format!("admittance.law: a law's name in quotes, not {v}")),
    }
}

/// `over` laid over `base`: tables merged key by key, anything else replaced.
fn lay_over(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => lay_over(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Takes `[law]` out of `table` and lays the running law's settings over the rest. An error
/// names the table and why: a law that does not exist, a law table that is not sections of the
/// manifest, or one that would choose the law itself.
pub fn resolve(table: &mut toml::Table) -> Result<(), String> {
    let Some(laws) = table.remove("law") else { return Ok(()) };
    let toml::Value::Table(laws) = laws else {
        return Err("[law]: a table of laws, e.g. [law.damped.admittance]".into());
    };
    let running = running_law(table)?;
    let mut chosen = None;
    for (name, settings) in laws {
        if Law::deserialize(toml::Value::String(name.clone())).is_err() {
            return Err(format!("[law.{name}]: no such law (laws: paper, damped)"));
        }
        let toml::Value::Table(settings) = settings else {
            return Err(format!("law.{name}: a table of manifest sections, e.g. [law.{name}.admittance]"));
        };
        for (section, v) in &settings {
            if !v.is_table() {
                return Err(format!("law.{name}.{section}: a manifest section (a table), not a value"));
            }
        }
        if settings.get("admittance").and_then(|a| a.get("law")).is_some() {
            return Err(format!(
                "law.{name}.admittance.law: the law is chosen by admittance.law, not in a law's table"
            ));
        }
        if name == running {
            chosen = Some(settings);
        }
    }
    if let Some(settings) = chosen {
        lay_over(table, settings);
    }
    Ok(())
}

/// The manifest's name for the place a setting of `law` goes: `law.<law>.<key>` when the
/// manifest keeps that law's settings in a table, else `<key>` itself.
pub fn key_for(table: &toml::Table, law: &str, key: &str) -> String {
    let has = table.get("law").and_then(|l| l.get(law)).is_some_and(toml::Value::is_table);
    if has {
        format!("law.{law}.{key}")
    } else {
        key.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const M: &str = r#"
[admittance]
law = "damped"
kz = -0.03
kxy = -7.0
[path_tracker]
kp = 100.0
[law.damped.admittance]
kxy = -3.0
ki = -0.02
[law.damped.path_tracker]
kp = 300.0
[law.paper.path_tracker]
kp = 50.0
"#;

    fn resolved(text: &str, sets: &[&str]) -> Result<toml::Table, String> {
        let mut t: toml::Table = toml::from_str(text).unwrap();
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        crate::sets::apply_sets(&mut t, &sets).map_err(|e| e.to_string())?;
        resolve(&mut t)?;
        crate::sets::apply_sets(&mut t, &sets).map_err(|e| e.to_string())?;
        Ok(t)
    }

    #[test]
    fn the_running_laws_settings_are_laid_over_and_the_others_dropped() {
        let t = resolved(M, &[]).unwrap();
        assert!(t.get("law").is_none());
        assert_eq!(t["admittance"]["kxy"].as_float(), Some(-3.0));
        assert_eq!(t["admittance"]["ki"].as_float(), Some(-0.02));
        assert_eq!(t["admittance"]["kz"].as_float(), Some(-0.03), "a key the law leaves is the manifest's");
        assert_eq!(t["path_tracker"]["kp"].as_float(), Some(300.0));
    }

    #[test]
    fn the_paper_law_is_one_key_away_and_a_set_always_wins() {
        let t = resolved(M, &["admittance.law=\"paper\""]).unwrap();
        assert_eq!(t["admittance"]["kxy"].as_float(), Some(-7.0));
        assert!(t["admittance"].get("ki").is_none());
        assert_eq!(t["path_tracker"]["kp"].as_float(), Some(50.0));
        let t = resolved(M, &["admittance.kxy=-4"]).unwrap();
        assert_eq!(t["admittance"]["kxy"].as_integer(), Some(-4), "the --set, not the law's -3");
        let t = resolved(&M.replace("law = \"damped\"\n", ""), &[]).unwrap();
        assert_eq!(t["admittance"]["kxy"].as_float(), Some(-7.0), "no law named: the paper's");
    }

    #[test]
    fn a_law_table_that_cannot_be_meant_is_named() {
        let e = resolved(&M.replace("law.paper.path_tracker", "law.dampd.path_tracker"), &[]).unwrap_err();
        assert!(e.contains("[law.dampd]: no such law"), "{e}");
        let e = resolved(&format!("{M}\n[law.damped]\nkp = 1.0\n"), &[]).unwrap_err();
        assert!(e.contains("law.damped.kp: a manifest section"), "{e}");
        let e = resolved(&M.replace("ki = -0.02", "law = \"paper\""), &[]).unwrap_err();
        assert!(e.contains("law.damped.admittance.law"), "{e}");
        let e = resolved("law = 1\n", &[]).unwrap_err();
        assert!(e.contains("[law]: a table of laws"), "{e}");
    }

    #[test]
    fn a_tuned_key_goes_where_the_manifest_keeps_the_law() {
        let t: toml::Table = toml::from_str(M).unwrap();
        assert_eq!(key_for(&t, "damped", "admittance.kxy"), "law.damped.admittance.kxy");
        let t: toml::Table = toml::from_str("[admittance]\nkz = 1.0\n").unwrap();
        assert_eq!(key_for(&t, "damped", "admittance.kxy"), "admittance.kxy");
    }
}
