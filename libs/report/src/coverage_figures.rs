//! The maps' pictures: passes and mean force over P (heat maps with the missed and the
//! out-of-band areas outlined) and the estimated surface in 3D in the force's colours.

use crate::coverage::Cleaned;
use crate::Figure;
use anyhow::Result;
use cabwipe_coverage::grid::Blocks;
use cabwipe_plots::maps::{heat_map, surface_3d, HeatMap, Outline, Surface3d};
use cabwipe_plots::{BLACK_LINE, GREY_LINE, RED_LINE};
use std::path::Path;

/// At most this many display cells along the longer side of a map.
const MAX_CELLS: usize = 120;
/// At most this many nodes along the longer side of the 3D surface.
const MAX_NODES: usize = 70;

pub fn draw(out: &Path, c: &Cleaned) -> Result<Vec<Figure>> {
    let maps = &c.measured.maps;
    let blocks = Blocks::at_most(maps.grid, MAX_CELLS);
    let (size, origin) = blocks.size_and_origin();
    // A block is in a set when more than half of its cells of the kind are.
    let share = |ids: &[usize], of: &dyn Fn(usize) -> bool, is: &dyn Fn(usize) -> bool| {
        let n = ids.iter().filter(|&&i| of(i)).count();
        n > 0 && 2 * ids.iter().filter(|&&i| of(i) && is(i)).count() > n
    };
    let planned = blocks.each(|ids| share(ids, &|_| true, &|i| maps.planned[i]));
    let missed = blocks.each(|ids| share(ids, &|i| maps.planned[i], &|i| !maps.covered(i)));
    let off_band = blocks.each(|ids| share(ids, &|i| maps.covered(i), &|i| !maps.in_band(i)));
    let passes = blocks.each(|ids| {
        let max = ids.iter().map(|&i| maps.passes[i]).max().unwrap_or(0);
        if max == 0 {
            f64::NAN
        } else {
            max as f64
        }
    });
    let force = blocks.each(|ids| {
        let v: Vec<f64> = ids.iter().map(|&i| maps.mean_force(i)).filter(|v| v.is_finite()).collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    });
    let set = c.set_point.abs();
    let force_range = (set * (1.0 - 2.0 * c.band), set * (1.0 + 2.0 * c.band));
    let max_passes = passes.iter().copied().filter(|v| v.is_finite()).fold(1.0, f64::max);
    let band_name = format!("force outside ±{:.0} %", 100.0 * c.band);
    let outlines = [
        Outline { cells: &planned, color: GREY_LINE, name: "planned area" },
        Outline { cells: &missed, color: RED_LINE, name: "not wiped" },
        Outline { cells: &off_band, color: BLACK_LINE, name: &band_name },
    ];
    fn map<'a>(
        b: &Blocks,
        (origin, size): (nalgebra::Vector2<f64>, f64),
        values: &'a [f64],
        range: (f64, f64),
        label: &'a str,
    ) -> HeatMap<'a> {
        HeatMap { x0: origin.x, y0: origin.y, cell: size, nx: b.nx, ny: b.ny, values, range, label }
    }
    let at = (origin, size);
    let labels = ("x_P (m)", "y_P (m)");
    let mut figures: Vec<Figure> = vec![
        (
            "coverage_passes",
            "Passes of the pad over P, from the measured contact (the planned area, where it was not wiped, and where the force left its band outlined)",
            heat_map(
                &out.join("coverage_passes"),
                "Passes of the pad (measured)",
                labels,
                &map(&blocks, at, &passes, (0.0, max_passes), "passes"),
                &outlines,
            )?,
        ),
        (
            "coverage_force",
            "Mean pressing force under the pad over P, measured (outlines as above)",
            heat_map(
                &out.join("coverage_force"),
                "Mean pressing force (measured)",
                labels,
                &map(&blocks, at, &force, force_range, "|f_z| (N)"),
                &outlines,
            )?,
        ),
    ];
    if let Some(s) = surface(out, c, force_range)? {
        figures.push((
            "coverage_surface",
            "The surface as the run measured it, in G, coloured by the mean pressing force (grey: wiped, but between lines too far apart for the surface to be measured there)",
            s,
        ));
    }
    Ok(figures)
}

fn surface(out: &Path, c: &Cleaned, range: (f64, f64)) -> Result<Option<Vec<std::path::PathBuf>>> {
    let f = &c.measured.field;
    let maps = &c.measured.maps;
    if f.nx < 2 || f.ny < 2 {
        return Ok(None);
    }
    let step = f.nx.max(f.ny).div_ceil(MAX_NODES).max(1);
    let (nx, ny) = (f.nx.div_ceil(step), f.ny.div_ceil(step));
    let g = maps.grid;
    let mut points = Vec::with_capacity(nx * ny);
    let mut values = Vec::with_capacity(nx * ny);
    for iy in 0..ny {
        for ix in 0..nx {
            let (jx, jy) = ((ix * step).min(f.nx - 1), (iy * step).min(f.ny - 1));
            let (uv, h) = f.node(jx, jy);
            let cell = g.cell_at(&uv).filter(|_| h.is_finite());
            let force = cell.map_or(f64::NAN, |i| maps.mean_force(i));
            // Wiped, but between lines too far apart to say the surface there: drawn grey.
            let v = if f.measured[jy * f.nx + jx] { force } else { f64::NAN };
            let p = c.frame.to_g(&uv, if force.is_finite() { h } else { f64::NAN });
            points.push([p.x, p.y, p.z]);
            values.push(v);
        }
    }
    if !values.iter().any(|v| v.is_finite()) {
        return Ok(None);
    }
    let s = Surface3d { nx, ny, points: &points, values: &values, range, label: "|f_z| (N)" };
    Ok(Some(surface_3d(&out.join("coverage_surface"), "Surface from the measured contact", &s)?))
}

/// The summary's section on what was cleaned.
pub fn markdown(files: &[std::path::PathBuf], c: &Cleaned, figures: &[Figure], rewipe: Option<&Path>) -> String {
    use std::fmt::Write as _;
    let maps = &c.measured.maps;
    let mut md = String::from("## What was cleaned (measured)\n\n");
    let names: Vec<String> =
        files.iter().map(|f| format!("`{}`", f.file_name().unwrap_or_default().to_string_lossy())).collect();
    let _ = writeln!(
        md,
        "From the measured contact alone (S from the joint positions and the tool, f_z from the sensor) of {}, \
         over the first run's planned area. The pad's footprint is laid on the surface the runs measured; a \
         cell counts as wiped within the band when more than half its time under the pad was within ±{:.0} % \
         of the set-point ({:.1} N).\n",
        names.join(", "),
        100.0 * c.band,
        c.set_point
    );
    let _ = writeln!(md, "| | measured | simulation truth |\n|---|---|---|");
    let truth = |f: fn(&cabwipe_coverage::maps::Maps) -> f64| {
        c.truth.as_ref().map_or("—".to_string(), |t| format!("{:.1} %", f(t)))
    };
    let _ = writeln!(md, "| planned area wiped | {:.1} % | {} |", maps.covered_pct(), truth(|t| t.covered_pct()));
    let _ =
        writeln!(md, "| ... within the force band | {:.1} % | {} |", maps.in_band_pct(), truth(|t| t.in_band_pct()));
    if let Some(e) = c.surface_error_rms_mm {
        let _ = writeln!(md, "\nThe measured surface is within {e:.2} mm RMS of the true one over the wiped area.");
    }
    if c.measured.steep > 0 {
        let _ = writeln!(
            md,
            "\n{} cycles in contact were left out: the surface there is steeper than ~78° to P.",
            c.measured.steep
        );
    }
    if c.regions.is_empty() {
        let _ = writeln!(md, "\nNothing of the planned area was missed.");
    } else {
        let area: f64 = c.regions.iter().map(|r| r.cells as f64 * 0.01).sum();
        let _ = writeln!(md, "\nMissed, or wiped outside the band: {} region(s), {area:.1} cm².", c.regions.len());
        match rewipe {
            Some(p) => {
                let _ = writeln!(
                    md,
                    "The re-wipe manifest `{}` covers them: `cabwipe launch {}`.",
                    p.display(),
                    p.display()
                );
            }
            None => {
                let _ = writeln!(md, "`cabwipe report … --rewipe OUT.toml` writes a manifest that wipes them again.");
            }
        }
    }
    md.push('\n');
    for (name, caption, _) in figures {
        let _ = writeln!(md, "### {caption}\n\n![{caption}]({name}.png)\n\n([SVG]({name}.svg))\n");
    }
    md
}
