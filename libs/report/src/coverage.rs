//! What was cleaned, from the runs' own measurements ([`cabwipe_coverage`]): the surface they
//! touched, the maps of passes and force over the first run's planned area, the truth beside
//! them when the runs were simulated, and the re-wipe manifest.

use crate::Recorded;
use anyhow::Result;
use cabwipe_config::manifest::Manifest;
use cabwipe_coverage::grid::Coverage;
use cabwipe_coverage::maps::{Cycle, Maps};
use cabwipe_coverage::rewipe::{self, Region, Rewipe};
use cabwipe_coverage::{Frame, Measured, Pad, Sample};
use cabwipe_interfaces::*;
use cabwipe_path_tracker::pattern::{Pattern, PatternParams};
use nalgebra::Vector3;
use serde_json::json;
use std::collections::HashSet;

/// One run: its manifest and its messages.
pub struct Run<'a> {
    pub manifest: &'a Manifest,
    pub recorded: &'a Recorded,
}

/// The measured maps of every run, and the truth's when there is one.
pub struct Cleaned {
    pub frame: Frame,
    pub pad: Pad,
    pub band: f64,
    /// The first run's force set-point (N, negative).
    pub set_point: f64,
    pub measured: Measured,
    /// The simulation's true contact points and force on the same grid (all runs simulated).
    pub truth: Option<Maps>,
    pub surface_error_rms_mm: Option<f64>,
    pub regions: Vec<Region>,
}

fn wiping(r: &Recorded) -> HashSet<u64> {
    r.statuses.iter().filter(|s| s.msg.phase == PHASE_WIPING).map(|s| s.msg.header.source_seq).collect()
}

/// The run's wiping cycles as the coverage measures them.
fn samples(run: u32, r: &Run) -> Vec<Sample> {
    let wiping = wiping(r.recorded);
    let dt = 1.0 / r.manifest.raw.run.rate_hz;
    r.recorded
        .contacts
        .iter()
        .map(|c| &c.msg)
        .filter(|c| c.flags & CONTACT_FLAG_TARED != 0 && wiping.contains(&c.header.source_seq))
        .map(|c| Sample::from_contact(run, c, dt, r.manifest.raw.admittance.fz))
        .collect()
}

/// The truth's maps: every run's true contact points, with the true normal force.
fn truth_maps(coverage: &Coverage, frame: &Frame, runs: &[Run], band: f64, pad_radius: f64) -> Maps {
    let mut maps = Maps::new(coverage, pad_radius);
    let mut points = Vec::new();
    for (k, r) in runs.iter().enumerate() {
        let wiping = wiping(r.recorded);
        let (dt, set) = (1.0 / r.manifest.raw.run.rate_hz, r.manifest.raw.admittance.fz.abs());
        let (mut travelled, mut last) = (0.0, None::<Vector3<f64>>);
        for t in r.recorded.truths.iter().map(|t| &t.msg).filter(|t| wiping.contains(&t.header.source_seq)) {
            let pressing = &t.contact_points[..t.contact_count as usize];
            if !pressing.is_empty() {
                let centre =
                    pressing.iter().fold(Vector3::zeros(), |a, p| a + Vector3::from(*p)) / pressing.len() as f64;
                travelled += last.map_or(0.0, |l| (centre - l).norm());
                last = Some(centre);
            }
            points.clear();
            points.extend(pressing.iter().map(|p| frame.plane.project(&Vector3::from(*p))));
            maps.stamp(&Cycle {
                run: k as u32,
                travelled,
                dt,
                force: t.normal_force,
                in_band: (t.normal_force - set).abs() <= band * set,
                points: &points,
            });
        }
    }
    maps
}

/// The pad as the first run's manifest gives it.
pub fn pad(m: &Manifest) -> Pad {
    let p = &m.raw.sim.pad;
    Pad { radius: p.radius, stiffness: p.stiffness, face_offset: p.face_offset, layout: p.layout() }
}

/// Measures what `runs` cleaned of the first run's planned area, `band` the force band (share);
/// `None` when no run was ever in contact while wiping.
pub fn cleaned(runs: &[Run], band: f64) -> Result<Option<Cleaned>> {
    let m = runs[0].manifest;
    let tracker = cabwipe_path_tracker::PathTracker::new(&m.raw.path_tracker, 0).map_err(anyhow::Error::msg)?;
    let pad = pad(m);
    let coverage = Coverage::new(tracker.pattern(), m.raw.sim.pad.sample_spacing(), pad.radius);
    let all: Vec<Sample> = runs.iter().enumerate().flat_map(|(k, r)| samples(k as u32, r)).collect();
    let Some(first) = all.iter().find(|s| s.touching()) else { return Ok(None) };
    let frame = Frame::facing(*tracker.plane(), &(first.rotation * Vector3::z()));
    let measured = cabwipe_coverage::measure(&all, &pad, &frame, &coverage, band);
    let simulated = runs.iter().all(|r| !r.recorded.truths.is_empty());
    let truth = simulated.then(|| truth_maps(&coverage, &frame, runs, band, pad.radius));
    let surface_error_rms_mm = simulated.then(|| surface_error(m, &frame, &measured)).flatten();
    let regions = rewipe::regions(&measured.maps, pad.radius / 2.0);
    Ok(Some(Cleaned {
        frame,
        pad,
        band,
        set_point: m.raw.admittance.fz,
        measured,
        truth,
        surface_error_rms_mm,
        regions,
    }))
}

/// RMS distance (mm) from the true surface of the estimate's nodes over the wiped cells, where
/// the estimate is measured (not extrapolated to the pad's rim beyond the path).
fn surface_error(m: &Manifest, frame: &Frame, measured: &Measured) -> Option<f64> {
    let truth = m.raw.sim.surface();
    let (f, g) = (&measured.field, measured.maps.grid);
    let (mut sum, mut n) = (0.0, 0usize);
    for iy in 0..f.ny {
        for ix in 0..f.nx {
            let (uv, h) = f.node(ix, iy);
            let Some(i) = g.cell_at(&uv).filter(|_| h.is_finite()) else { continue };
            if !(measured.maps.covered(i) && f.measured[iy * f.nx + ix]) {
                continue;
            }
            let (d, _) = truth.query(&frame.to_g(&uv, h).into());
            sum += d * d;
            n += 1;
        }
    }
    (n > 0).then(|| 1e3 * (sum / n as f64).sqrt())
}

/// The `--json` figures of the maps.
pub fn json(c: &Cleaned) -> serde_json::Value {
    let extent = c
        .measured
        .surface
        .extent()
        .map(|(lo, hi)| json!({ "u_m": [lo[0], hi[0]], "v_m": [lo[1], hi[1]], "height_m": [lo[2], hi[2]] }));
    let regions: Vec<serde_json::Value> = c
        .regions
        .iter()
        .map(|r| json!({ "lo": [r.lo.x, r.lo.y], "hi": [r.hi.x, r.hi.y], "area_cm2": r.cells as f64 * 0.01 }))
        .collect();
    let maps = &c.measured.maps;
    json!({
        "measured_coverage_pct": maps.covered_pct(),
        "force_band_coverage_pct": maps.in_band_pct(),
        "force_band_pct": 100.0 * c.band,
        "max_passes": maps.passes.iter().zip(&maps.planned).filter(|(_, p)| **p).map(|(n, _)| *n).max().unwrap_or(0),
        "surface_extent": extent,
        "surface_error_rms_mm": c.surface_error_rms_mm,
        "truth_coverage_pct": c.truth.as_ref().map(|t| t.covered_pct()),
        "truth_force_band_coverage_pct": c.truth.as_ref().map(|t| t.in_band_pct()),
        "cycles_mapped": c.measured.used,
        "cycles_too_steep": c.measured.steep,
        "cycles_tilted": c.measured.tilted,
        "cycles_light": c.measured.light,
        "missed_regions": regions,
    })
}

/// Writes the re-wipe manifest of `c`'s missed regions to `out`, from the first recording's
/// manifest; `false` when nothing was missed (nothing written).
pub fn write_rewipe(
    rec: &cabwipe_recording::Recording,
    m: &Manifest,
    c: &Cleaned,
    out: &std::path::Path,
) -> Result<bool> {
    let spacing = c.pad.radius;
    let Some(plan) = rewipe::plan(&c.regions, spacing) else { return Ok(false) };
    let plane = &c.frame.plane;
    let (params, origin) = match plan {
        Rewipe::Raster { centre, width, height, spacing } => {
            (PatternParams::Raster { width, height, spacing }, plane.to_world(&centre))
        }
        Rewipe::Polyline { points, corner_radius } => {
            // Rounded corners where the path's segments allow them, sharp ones otherwise.
            let rounded = PatternParams::Polyline { points: points.clone(), corner_radius };
            let params = if rounded.validate().is_ok() {
                rounded
            } else {
                PatternParams::Polyline { points, corner_radius: 0.0 }
            };
            (params, plane.origin)
        }
    };
    let pattern = toml::Table::try_from(&params)?;
    let area: f64 = c.regions.iter().map(|r| r.cells as f64 * 0.01).sum();
    let header = format!(
        "# Re-wipe of `{}` ({}): {} region(s), {area:.1} cm² of the planned area not wiped within ±{:.0} % of\n\
         # the set-point, each covered by a raster {:.0} mm apart. Written by `cabwipe report --rewipe`;\n\
         # everything else is the recorded run's manifest.",
        m.raw.run.name,
        rec.path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        c.regions.len(),
        100.0 * c.band,
        spacing * 1e3
    );
    let name = format!("{}_rewipe", m.raw.run.name);
    // Time for the approach, the pattern at its speed twice over, and the retract — at least
    // the recorded run's limit (which may be what cut it short).
    let length = Pattern::build(&params).map(|p| p.length()).unwrap_or(0.0);
    let limit = (60.0 + 2.0 * length / m.raw.path_tracker.cv).max(m.raw.run.max_duration_s).ceil();
    cabwipe_config::derived::write_from_recording(rec, out, &header, |t| {
        if let Some(toml::Value::Table(run)) = t.get_mut("run") {
            run.insert("name".into(), name.into());
            run.insert("max_duration_s".into(), limit.into());
            run.remove("reference");
        }
        if let Some(toml::Value::Table(pt)) = t.get_mut("path_tracker") {
            pt.insert("pattern".into(), toml::Value::Table(pattern));
            if let Some(toml::Value::Table(pl)) = pt.get_mut("plane") {
                pl.insert("origin".into(), toml::Value::from(vec![origin.x, origin.y, origin.z]));
            }
        }
    })?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use cabwipe_path_tracker::pattern::PatternParams;

    /// What `--rewipe` writes of a pattern reads back as the same pattern (every variant).
    #[test]
    fn a_pattern_written_as_toml_reads_back_the_same() {
        for p in [
            PatternParams::Raster { width: 0.179, height: 0.1, spacing: 0.05 },
            PatternParams::Polyline { points: vec![[0.0, 0.0], [0.1, 0.0], [0.1, 0.05]], corner_radius: 0.02 },
            PatternParams::Spiral { pitch: 0.03, outer_radius: 0.1, inner_radius: None },
            PatternParams::Spiral { pitch: 0.03, outer_radius: 0.1, inner_radius: Some(0.02) },
        ] {
            let t = toml::Table::try_from(&p).unwrap();
            let back: PatternParams = toml::Value::Table(t.clone()).try_into().unwrap();
            assert_eq!(back, p, "{t}");
        }
    }
}
