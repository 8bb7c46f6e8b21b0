//! `--set key=value` overrides of a manifest (replay, report, swap): parsed as TOML values and
//! applied to the manifest's table before it is loaded and checked like any manifest.

use anyhow::{bail, Context, Result};

/// `key=value` → (dotted key, TOML value). Values are TOML (`-0.05`, `true`, `[1, 2]`, `"x"`);
/// anything that is not valid TOML is taken as a string.
fn parse_set(kv: &str) -> Result<(Vec<String>, toml::Value)> {
    let Some((k, v)) = kv.split_once('=') else { bail!("--set `{kv}`: expected key=value (e.g. admittance.kz=-0.05)") };
    let path: Vec<String> = k.trim().split('.').map(|s| s.trim().to_string()).collect();
    if path.len() < 2 || path.iter().any(|p| p.is_empty()) {
        bail!("--set `{kv}`: the key must be section.field (e.g. admittance.kz)");
    }
    let value = toml_value(v).unwrap_or_else(|| toml::Value::String(v.trim().to_string()));
    Ok((path, value))
}

/// A value as written on the command line, read as TOML (`-0.05`, `true`, `[1, 2]`, `"x"`):
/// `None` if it is not one. The one reading of `--set`'s values, for manifests and nodes alike.
pub fn toml_value(v: &str) -> Option<toml::Value> {
    toml::from_str::<toml::Table>(&format!("v = {}", v.trim())).ok().and_then(|mut t| t.remove("v"))
}

/// Applies `key=value` overrides to a manifest table (sections created as needed; whether the
/// key exists is checked when the manifest is loaded).
pub fn apply_sets(table: &mut toml::Table, sets: &[String]) -> Result<()> {
    for kv in sets {
        let (path, value) = parse_set(kv)?;
        let mut t = &mut *table;
        for p in &path[..path.len() - 1] {
            let entry = t.entry(p.clone()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = match entry {
                toml::Value::Table(t) => t,
                _ => bail!("--set `{kv}`: `{p}` is a value, not a section"),
            };
        }
        t.insert(path[path.len() - 1].clone(), value);
    }
    Ok(())
}

/// Parses a comma-separated list of finite numbers; `what` names the argument in errors.
pub fn number_list(s: &str, what: &str) -> Result<Vec<f64>> {
    if s.trim().is_empty() {
        return Ok(Vec::new());
    }
    s.split(',')
        .enumerate()
        .map(|(i, v)| {
            let x: f64 = v
                .trim()
                .parse()
                .with_context(|| format!("{what}: value {} (`{}`) is not a number", i + 1, v.trim()))?;
            if !x.is_finite() {
                bail!("{what}: value {} (`{}`) is not finite", i + 1, v.trim());
            }
            Ok(x)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_toml_and_sections_are_made() {
        let mut t: toml::Table = toml::from_str("[admittance]\nkz = -0.1\n").unwrap();
        apply_sets(
            &mut t,
            &["admittance.kz=-0.05".into(), "sensor.netft.address=10.0.0.2".into(), "run.seed=[1, 2]".into()],
        )
        .unwrap();
        assert_eq!(t["admittance"]["kz"].as_float(), Some(-0.05));
        assert_eq!(t["sensor"]["netft"]["address"].as_str(), Some("10.0.0.2"), "not TOML: a string");
        assert_eq!(t["run"]["seed"].as_array().map(|a| a.len()), Some(2));
        let e = apply_sets(&mut t, &["admittance.kz.x=1".into()]).unwrap_err().to_string();
        assert!(e.contains("`kz` is a value, not a section"), "{e}");
        assert!(apply_sets(&mut t, &["kz=1".into()]).unwrap_err().to_string().contains("section.field"));
        assert!(apply_sets(&mut t, &["admittance.kz".into()]).unwrap_err().to_string().contains("key=value"));
    }
}
