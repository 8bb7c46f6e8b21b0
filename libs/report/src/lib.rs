//! A run's report from its recording alone (the manifest and URDF it carries): the metrics of
//! `cabwipe sim` under the same names, and, as the paper draws them (Fig. 7–11), the contact path
//! on P against the reference, the contact path in 3D, f_z against its set-point, the tracking
//! error and the alignment error over time — PNG and SVG, with a Markdown summary that embeds
//! them and a `metrics.json`. And what was cleaned, from the runs' own measurements
//! ([`coverage`]): maps of passes and force over the planned area, over one run or several
//! (a first pass and its re-wipes), and the re-wipe manifest of what was missed.

pub mod coverage;
mod coverage_figures;

use anyhow::{Context, Result};
use cabwipe_config::manifest::Manifest;
use cabwipe_interfaces::*;
use cabwipe_metrics::{alignment_deg, GraphMetrics, Metrics};
use cabwipe_plots::{lines, path_3d, Series, BLUE_LINE, ORANGE_LINE, RED_LINE};
use cabwipe_recording::{Recording, Stamped, META_RUN};
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// At most this many points per line (SVGs stay small; the eye cannot tell).
const MAX_POINTS: usize = 4000;

fn thin<T: Copy>(v: &[T]) -> Vec<T> {
    let step = v.len().div_ceil(MAX_POINTS).max(1);
    v.iter().step_by(step).copied().collect()
}

fn topic<T: cabwipe_recording::Message>(rec: &Recording, service: &str) -> Result<Vec<Stamped<T>>> {
    Ok(rec.topic::<T>(&cabwipe_recording::topic_of(service))?)
}

/// What a report wrote and found.
pub struct Report {
    /// The recording's manifest (with its seed).
    pub manifest: Manifest,
    pub seed: u64,
    pub metrics: Metrics,
    /// `metrics.json`'s content: the metrics with the run's name, seed, recording and files.
    pub json: serde_json::Value,
    pub summary: PathBuf,
    pub figures: usize,
}

/// How to map what was cleaned.
#[derive(Debug, Clone)]
pub struct Options {
    /// The force band (a share of the set-point: 0.3 = ±30 %).
    pub force_band: f64,
    /// Write the re-wipe manifest of the missed regions here.
    pub rewipe: Option<PathBuf>,
}

impl Default for Options {
    fn default() -> Self {
        Options { force_band: 0.3, rewipe: None }
    }
}

/// The recorded messages a report reads.
pub struct Recorded {
    statuses: Vec<Stamped<TrackingStatus>>,
    contacts: Vec<Stamped<ContactState>>,
    truths: Vec<Stamped<SimTruth>>,
    acts: Vec<Stamped<ActuatorStatus>>,
}

/// The lines of the figures, in P, G and time.
struct Traces {
    reference: Vec<(f64, f64)>,
    projected: Vec<(f64, f64)>,
    path3: Vec<(f64, f64, f64)>,
    fz: Vec<(f64, f64)>,
    setpoint: [(f64, f64); 2],
    eps: Vec<(f64, f64)>,
    align: Vec<(f64, f64)>,
}

/// One figure: its file stem, its caption, the files written.
type Figure = (&'static str, &'static str, Vec<PathBuf>);

/// A recording opened for the report: the file, its manifest (loaded from a scratch folder that
/// lives as long as this) and its messages.
struct Opened {
    rec: Recording,
    manifest: Manifest,
    recorded: Recorded,
    _dir: cabwipe_config::tempdir::TempDir,
}

fn open(file: &Path) -> Result<Opened> {
    let rec = cabwipe_config::derived::open(file)?;
    let dir = cabwipe_config::tempdir::TempDir::new("report")?;
    let manifest = cabwipe_config::derived::manifest(&rec, &[], &dir.0)?;
    let recorded = Recorded {
        statuses: topic(&rec, services::TRACKING_STATUS)?,
        contacts: topic(&rec, services::CONTACT_STATE)?,
        truths: topic(&rec, services::SIM_TRUTH)?,
        acts: topic(&rec, services::ACTUATOR_STATUS)?,
    };
    if recorded.statuses.is_empty() || recorded.contacts.is_empty() {
        anyhow::bail!(
            "{}: the recording has no tracking status or contact state messages: nothing to report",
            file.display()
        );
    }
    Ok(Opened { rec, manifest, recorded, _dir: dir })
}

/// The report of the recordings `files` into `out` (default: the first FILE without `.mcap`,
/// plus `_report`): the first run's Table I row and figures, and what all of them cleaned of
/// the first run's planned area.
pub fn report(files: &[PathBuf], out: Option<&Path>, opts: &Options) -> Result<Report> {
    let Some(file) = files.first() else { anyhow::bail!("no recording given") };
    if !(opts.force_band > 0.0 && opts.force_band < 1.0) {
        anyhow::bail!("--force-band {}: give a share of the set-point in (0, 100) %", 100.0 * opts.force_band);
    }
    let opened: Vec<Opened> = files.iter().map(|f| open(f)).collect::<Result<_>>()?;
    let (rec, m, r) = (&opened[0].rec, &opened[0].manifest, &opened[0].recorded);
    let (gm, metrics) = replay_metrics(m, r)?;
    let traces = traces(m, r)?;
    let out = out.map(Path::to_path_buf).unwrap_or_else(|| {
        let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
        file.with_file_name(format!("{stem}_report"))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let figures = draw(&out, &traces)?;
    let runs: Vec<coverage::Run> =
        opened.iter().map(|o| coverage::Run { manifest: &o.manifest, recorded: &o.recorded }).collect();
    let cleaned = coverage::cleaned(&runs, opts.force_band)?;
    let maps = match &cleaned {
        Some(c) => coverage_figures::draw(&out, c)?,
        None => Vec::new(),
    };

    let seed: u64 = rec.metadata[META_RUN].get("seed").and_then(|s| s.parse().ok()).unwrap_or(m.raw.run.seed);
    let mut md = markdown(file, rec, m, &metrics, &figures);
    let rewipe = match (&opts.rewipe, &cleaned) {
        (Some(p), Some(c)) => coverage::write_rewipe(rec, m, c, p)?.then(|| p.clone()),
        _ => None,
    };
    if let Some(c) = &cleaned {
        md.push_str(&coverage_figures::markdown(files, c, &maps, rewipe.as_deref()));
    }
    let md_path = out.join("summary.md");
    std::fs::write(&md_path, md).with_context(|| format!("cannot write {}", md_path.display()))?;
    let mut v = serde_json::to_value(&metrics)?;
    v["name"] = serde_json::json!(m.raw.run.name);
    v["seed"] = serde_json::json!(seed);
    v["recording"] = serde_json::json!(file.display().to_string());
    v["recording_closed_cleanly"] = serde_json::json!(rec.clean);
    v["missed_cycles"] = serde_json::json!(gm.last_truth.map_or(0, |t| t.missed_cycles));
    if let Some(r) = &m.raw.run.reference {
        v["paper"] = serde_json::to_value(r)?;
    }
    match &cleaned {
        Some(c) => {
            let cj = coverage::json(c);
            for (k, x) in cj.as_object().into_iter().flatten() {
                v[k] = x.clone();
            }
            // Over several runs, the truth's coverage is all of them, as the measured one.
            if let (true, Some(t)) = (files.len() > 1, &c.truth) {
                v["coverage_pct"] = serde_json::json!(t.covered_pct());
            }
        }
        None => v["measured_coverage_pct"] = serde_json::json!(null),
    }
    v["runs"] = serde_json::json!(files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>());
    v["rewipe"] = serde_json::json!(rewipe.as_ref().map(|p| p.display().to_string()));
    let files: Vec<String> =
        figures.iter().chain(&maps).flat_map(|f| f.2.iter().map(|p| p.display().to_string())).collect();
    v["figures"] = serde_json::json!(files);
    v["summary"] = serde_json::json!(md_path.display().to_string());
    std::fs::write(out.join("metrics.json"), serde_json::to_string_pretty(&v)?)?;
    Ok(Report { manifest: m.clone(), seed, metrics, json: v, summary: md_path, figures: figures.len() + maps.len() })
}

/// Metrics, as `launch` computes them live, the messages of each sample paired: fed in the
/// order of their samples (the recorder drains one service after another, so in the file one
/// may run ahead of the others by as many samples as a slow poll lets through — more than the
/// live pairing's window of 200 in lockstep on a loaded machine).
fn replay_metrics(m: &Manifest, r: &Recorded) -> Result<(GraphMetrics, Metrics)> {
    let (statuses, contacts, truths) = (&r.statuses, &r.contacts, &r.truths);
    let mut gm = GraphMetrics::new(m, !truths.is_empty())?;
    let (mut i, mut j, mut k) = (0, 0, 0);
    let seq = |h: &Header| h.source_seq;
    loop {
        let next = [
            statuses.get(i).map(|s| (seq(&s.msg.header), s.index)),
            contacts.get(j).map(|c| (seq(&c.msg.header), c.index)),
            truths.get(k).map(|t| (seq(&t.msg.header), t.index)),
        ];
        let Some((which, _)) = next.iter().enumerate().filter_map(|(w, x)| x.map(|x| (w, x))).min_by_key(|x| x.1)
        else {
            break;
        };
        match which {
            0 => {
                gm.status(statuses[i].msg);
                i += 1;
            }
            1 => {
                gm.contact(contacts[j].msg);
                j += 1;
            }
            _ => {
                gm.truth(truths[k].msg);
                k += 1;
            }
        }
        gm.pair();
    }
    let period = 1.0 / m.raw.run.rate_hz;
    let rejected = r.acts.last().map_or(0, |s| s.msg.rejected);
    let metrics = gm.metrics(period, rejected, false);
    Ok((gm, metrics))
}

fn traces(m: &Manifest, r: &Recorded) -> Result<Traces> {
    let (statuses, contacts, truths) = (&r.statuses, &r.contacts, &r.truths);
    let t = |h: &Header| h.source_stamp_ns as f64 * 1e-9;
    let wiping: HashSet<u64> =
        statuses.iter().filter(|s| s.msg.phase == PHASE_WIPING).map(|s| s.msg.header.source_seq).collect();
    let tracker = cabwipe_path_tracker::PathTracker::new(&m.raw.path_tracker, 0).map_err(anyhow::Error::msg)?;
    let pattern = tracker.pattern();
    let n_ref = ((pattern.length() / 0.002).ceil() as usize).clamp(2, 20_000);
    let reference: Vec<(f64, f64)> =
        (0..=n_ref).map(|i| pattern.point(pattern.length() * i as f64 / n_ref as f64)).map(|p| (p.x, p.y)).collect();
    let projected: Vec<(f64, f64)> = statuses
        .iter()
        .filter(|s| s.msg.phase == PHASE_WIPING)
        .map(|s| (s.msg.projected[0], s.msg.projected[1]))
        .collect();
    let path3: Vec<(f64, f64, f64)> = contacts
        .iter()
        .filter(|c| wiping.contains(&c.msg.header.source_seq))
        .map(|c| (c.msg.position_g[0], c.msg.position_g[1], c.msg.position_g[2]))
        .collect();
    let fz: Vec<(f64, f64)> = contacts
        .iter()
        .filter(|c| c.msg.flags & CONTACT_FLAG_TARED != 0)
        .map(|c| (t(&c.msg.header), c.msg.wrench_s[2]))
        .collect();
    let (t0, t1) = (fz.first().map_or(0.0, |p| p.0), fz.last().map_or(0.0, |p| p.0));
    let setpoint = [(t0, m.raw.admittance.fz), (t1, m.raw.admittance.fz)];
    let eps: Vec<(f64, f64)> = statuses
        .iter()
        .filter(|s| s.msg.phase == PHASE_WIPING)
        .map(|s| (t(&s.msg.header), s.msg.tracking_error * 1e3))
        .collect();
    let align: Vec<(f64, f64)> = truths
        .iter()
        .filter(|x| wiping.contains(&x.msg.header.source_seq))
        .map(|x| (t(&x.msg.header), alignment_deg(&x.msg.tool_axis, &x.msg.surface_normal)))
        .collect();

    Ok(Traces { reference, projected, path3, fz, setpoint, eps, align })
}

/// The figures, PNG and SVG, in `out`.
fn draw(out: &Path, t: &Traces) -> Result<Vec<Figure>> {
    let Traces { reference, projected, path3, fz, setpoint, eps, align } = t;
    let mut figures: Vec<Figure> = vec![
        (
            "path_plane",
            "Contact path on the pattern plane P (wiping phase) against the reference path",
            lines(
                &out.join("path_plane"),
                "Contact path on the pattern plane P",
                "x_P (m)",
                "y_P (m)",
                &[
                    Series { name: "contact point", points: &thin(projected), color: BLUE_LINE },
                    Series { name: "reference path", points: reference, color: RED_LINE },
                ],
                true,
            )?,
        ),
        (
            "path_3d",
            "Contact path in G (wiping phase)",
            path_3d(&out.join("path_3d"), "Contact path in G", &thin(path3))?,
        ),
        (
            "force_z",
            "Contact force f_z in S against its set-point",
            lines(
                &out.join("force_z"),
                "Contact force f_z",
                "t (s)",
                "f_z (N)",
                &[
                    Series { name: "measured f_z", points: &thin(fz), color: BLUE_LINE },
                    Series { name: "set-point", points: setpoint, color: RED_LINE },
                ],
                false,
            )?,
        ),
        (
            "tracking_error",
            "Tracking error ε on P (wiping phase)",
            lines(
                &out.join("tracking_error"),
                "Tracking error on P",
                "t (s)",
                "ε (mm)",
                &[Series { name: "ε", points: &thin(eps), color: ORANGE_LINE }],
                false,
            )?,
        ),
    ];
    if !align.is_empty() {
        figures.push((
            "alignment",
            "Angle between the tool axis and the true surface normal (simulation truth)",
            lines(
                &out.join("alignment"),
                "Alignment error",
                "t (s)",
                "angle (deg)",
                &[Series { name: "tool axis vs normal", points: &thin(align), color: BLUE_LINE }],
                false,
            )?,
        ));
    }

    Ok(figures)
}

fn markdown(file: &Path, rec: &Recording, m: &Manifest, s: &Metrics, figures: &[Figure]) -> String {
    let mut md = String::new();
    let r = &m.raw;
    let _ = writeln!(md, "# {} — run report\n", r.run.name);
    let _ = writeln!(
        md,
        "From `{}`{}. Robot `{}` → `{}`, {} Hz, pattern completed: **{}** (final phase {}, fault: {}).\n",
        file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        if rec.clean { "" } else { " (**not closed cleanly**: the figures end where the file does)" },
        r.robot.base,
        r.robot.tip,
        r.run.rate_hz,
        if s.completed { "yes" } else { "no" },
        s.final_phase,
        s.fault
    );
    let _ = writeln!(md, "## Table I\n");
    let _ = writeln!(md, "| | μ_ε (mm) | s_ε (mm) | μ_fz (N) | s_fz (N) |\n|---|---|---|---|---|");
    let _ = writeln!(
        md,
        "| this run | {:.2} | {:.2} | {:.2} | {:.2} |",
        s.tracking_error_mm.mean, s.tracking_error_mm.std, s.force_z_n.mean, s.force_z_n.std
    );
    if let Some(p) = &r.run.reference {
        let _ = writeln!(
            md,
            "| paper | {:.2} | {:.2} | {:.2} | {:.2} |",
            p.tracking_error_mean_mm, p.tracking_error_std_mm, p.force_z_mean_n, p.force_z_std_n
        );
    }
    let _ = writeln!(
        md,
        "\nSet-point f_z = {:.1} N. Contact phase {:.1} s of {:.1} s. Alignment error mean {:.2}°, max {:.2}°. Coverage {:.1} %. Joint-limit hits {}. Force-limit pauses {}.\n",
        r.admittance.fz,
        s.contact_duration_s,
        s.duration_s,
        s.alignment_error_deg.mean,
        s.alignment_error_deg.max,
        s.coverage_pct,
        s.joint_limit_hits,
        s.force_limit_pauses
    );
    let _ = writeln!(md, "## Figures\n");
    for (name, caption, files) in figures {
        let _ = writeln!(md, "### {caption}\n\n![{caption}]({name}.png)\n\n([SVG]({name}.svg))\n");
        let _ = files;
    }
    md
}
