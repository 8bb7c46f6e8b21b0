//! The maps over P: per 1 mm cell, the time the pad spent on it, its passes, the force it was
//! wiped with and the time within the force band — fed one cycle's footprint at a time, on the
//! grid and with the stamp of the simulation's truth-based coverage ([`Coverage`]).

use crate::grid::{Coverage, Grid};
use nalgebra::Vector2;

/// A cell touched again after the pad's centre has travelled this many pad diameters since
/// it last touched it starts a new pass (the rim's flicker at the footprint's edge does not).
pub const PASS_GAP_DIAMETERS: f64 = 1.0;
/// A cell counts as wiped within the band when at least this share of its time under the pad
/// was.
pub const BAND_SHARE: f64 = 0.5;

/// One cycle's footprint, as [`Maps::stamp`] takes it.
#[derive(Debug, Clone, Copy)]
pub struct Cycle<'a> {
    pub run: u32,
    /// The path the pad's centre has travelled in this run so far (m).
    pub travelled: f64,
    pub dt: f64,
    /// The pressing force (N, ≥ 0) and whether it was within the band.
    pub force: f64,
    pub in_band: bool,
    /// The pressing points, in P.
    pub points: &'a [Vector2<f64>],
}

#[derive(Debug, Clone)]
pub struct Maps {
    pub grid: Grid,
    pub planned: Vec<bool>,
    stamp_radius: f64,
    pass_gap: f64,
    /// Seconds under the pad, N·s of force, seconds within the band, passes.
    pub time: Vec<f64>,
    pub impulse: Vec<f64>,
    pub band_time: Vec<f64>,
    pub passes: Vec<u32>,
    last: Vec<(u32, f64)>,
    marked: Vec<u64>,
    cycle: u64,
}

impl Maps {
    /// Empty maps on `coverage`'s grid and planned area, for a pad of `pad_radius` (m).
    pub fn new(coverage: &Coverage, pad_radius: f64) -> Maps {
        let grid = coverage.grid();
        let n = grid.nx * grid.ny;
        Maps {
            grid,
            planned: coverage.planned().to_vec(),
            stamp_radius: coverage.stamp_radius(),
            pass_gap: PASS_GAP_DIAMETERS * 2.0 * pad_radius,
            time: vec![0.0; n],
            impulse: vec![0.0; n],
            band_time: vec![0.0; n],
            passes: vec![0; n],
            last: vec![(u32::MAX, f64::NEG_INFINITY); n],
            marked: vec![0; n],
            cycle: 0,
        }
    }

    /// Adds one cycle: every cell within the stamp of a pressing point, once.
    pub fn stamp(&mut self, c: &Cycle) {
        self.cycle += 1;
        let (grid, r, cycle, gap) = (self.grid, self.stamp_radius, self.cycle, self.pass_gap);
        for p in c.points {
            let Maps { time, impulse, band_time, passes, last, marked, .. } = self;
            grid.each_in_disk(*p, r, |i| {
                if marked[i] == cycle {
                    return;
                }
                marked[i] = cycle;
                if last[i].0 != c.run || c.travelled - last[i].1 > gap {
                    passes[i] += 1;
                }
                last[i] = (c.run, c.travelled);
                time[i] += c.dt;
                impulse[i] += c.force * c.dt;
                if c.in_band {
                    band_time[i] += c.dt;
                }
            });
        }
    }

    /// Whether cell `i` was under the pad at all.
    pub fn covered(&self, i: usize) -> bool {
        self.time[i] > 0.0
    }

    /// Whether cell `i` was wiped within the force band (see [`BAND_SHARE`]).
    pub fn in_band(&self, i: usize) -> bool {
        self.time[i] > 0.0 && self.band_time[i] >= BAND_SHARE * self.time[i]
    }

    /// The mean pressing force on cell `i` while under the pad (N); NaN where never.
    pub fn mean_force(&self, i: usize) -> f64 {
        if self.time[i] > 0.0 {
            self.impulse[i] / self.time[i]
        } else {
            f64::NAN
        }
    }

    fn planned_share(&self, f: impl Fn(usize) -> bool) -> f64 {
        let planned = self.planned.iter().filter(|p| **p).count();
        let hit = (0..self.planned.len()).filter(|&i| self.planned[i] && f(i)).count();
        if planned == 0 {
            0.0
        } else {
            100.0 * hit as f64 / planned as f64
        }
    }

    /// Share of the planned area under the pad at least once (%).
    pub fn covered_pct(&self) -> f64 {
        self.planned_share(|i| self.covered(i))
    }

    /// Share of the planned area wiped within the force band (%).
    pub fn in_band_pct(&self) -> f64 {
        self.planned_share(|i| self.in_band(i))
    }
}
