//! The identified tool written into a copy of the manifest: `[tool] mass, com` and
//! `[frame_transform] bias`, every other line — comments included — as the user wrote it
//! (toml_edit), with a comment at the top that says what was calibrated, when and how well.

use crate::ident::Identified;
use anyhow::{Context, Result};
use std::path::Path;
use toml_edit::{value, Array, DocumentMut, Item, Table};

fn floats(v: &[f64], digits: usize) -> Item {
    let mut a = Array::new();
    for x in v {
        a.push(round(*x, digits));
    }
    value(a)
}

fn round(x: f64, digits: usize) -> f64 {
    let s = 10f64.powi(digits as i32);
    (x * s).round() / s
}

/// The manifest's text with the identified values set.
pub fn calibrated(text: &str, source: &Path, id: &Identified, poses: usize, date: &str) -> Result<String> {
    let mut doc: DocumentMut = text.parse().with_context(|| format!("{}: not TOML", source.display()))?;
    let tool = doc
        .get_mut("tool")
        .and_then(Item::as_table_like_mut)
        .with_context(|| format!("{}: no [tool] table", source.display()))?;
    tool.insert("mass", value(round(id.mass, 4)));
    tool.insert("com", floats(&id.com, 4));
    if doc.get("frame_transform").is_none() {
        doc.insert("frame_transform", Item::Table(Table::new()));
    }
    let ft = doc["frame_transform"].as_table_like_mut().context("[frame_transform] is not a table")?;
    ft.insert("bias", floats(&id.bias, 4));
    let head = format!(
        "# [tool] mass, com and [frame_transform] bias: cabwipe calibrate tool, {date}, from {poses} static\n\
         # poses (fit residual {:.3} N, {:.4} N·m rms; condition {:.1} / {:.1}). The bias is used as\n\
         # is with tare_samples = 0; with a tare at start-up it is measured again then.\n",
        id.residual_force_rms, id.residual_torque_rms, id.condition_force, id.condition_torque
    );
    Ok(head + &doc.to_string())
}

/// Today's date (UTC) as YYYY-MM-DD, from the system clock (days to civil: H. Hinnant's
/// algorithm).
pub fn today() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id() -> Identified {
        Identified {
            mass: 0.30012,
            com: [0.0001, -0.0002, 0.05004],
            bias: [1.2, -0.8, 2.5, 0.03, -0.02, 0.01],
            drift: [0.0; 6],
            condition_force: 3.0,
            condition_torque: 4.0,
            residual_force_rms: 0.01,
            residual_torque_rms: 0.0002,
            residuals: vec![],
        }
    }

    #[test]
    fn only_the_calibrated_keys_change_and_comments_stay() {
        let text = "# my cell\n[run]\nname = \"x\" # the name\n\n[tool]\nsensor = { xyz = [0.0, 0.0, 0.02] }\nmass = 0.45 # guessed\ncom = [0.0, 0.0, 0.075]\n";
        let out = calibrated(text, Path::new("m.toml"), &id(), 12, "2026-12-21").unwrap();
        assert!(out.contains("# my cell") && out.contains("name = \"x\" # the name"), "{out}");
        let v: toml::Table = out.parse().unwrap();
        assert_eq!(v["tool"]["mass"].as_float(), Some(0.3001));
        assert_eq!(v["tool"]["com"].as_array().unwrap().len(), 3);
        assert_eq!(v["tool"]["com"][2].as_float(), Some(0.05));
        assert_eq!(v["frame_transform"]["bias"][2].as_float(), Some(2.5));
        assert_eq!(v["tool"]["sensor"]["xyz"][2].as_float(), Some(0.02));
        assert!(out.starts_with("# [tool] mass, com and [frame_transform] bias: cabwipe calibrate tool, 2026-12-21"));
    }

    #[test]
    fn a_manifest_without_a_tool_table_is_named() {
        let e = calibrated("[run]\n", Path::new("m.toml"), &id(), 12, "d").unwrap_err();
        assert!(e.to_string().contains("m.toml: no [tool] table"), "{e}");
    }

    #[test]
    fn the_date_is_the_civil_date() {
        let d = today();
        assert_eq!(d.len(), 10);
        let out = std::process::Command::new("date").args(["-u", "+%Y-%m-%d"]).output().unwrap();
        assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), d);
    }
}
