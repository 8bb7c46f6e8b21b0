//! The coverage maps as the run fills them, for the recording and the live view: each contact
//! state of the wiping phase stamps the pad's measured footprint ([`cabwipe_coverage`]) — on
//! the tangent plane under the pad, as no surface has been fitted yet — and once a second two
//! `nav_msgs/OccupancyGrid`s go out on P: `/viz/coverage/passes` (passes, 0–100) and
//! `/viz/coverage/force` (the mean pressing force, 50 = the set-point, 100 = twice it; −1 where
//! the pad has not been). `cabwipe report` redraws the maps after the run on the fitted surface.

use anyhow::Result;
use cabwipe_coverage::grid::{Blocks, Coverage};
use cabwipe_coverage::maps::{Cycle, Maps};
use cabwipe_coverage::surface::HeightField;
use cabwipe_coverage::{Frame, Pad, Sample};
use cabwipe_interfaces::{ContactState, TrackingStatus, CONTACT_FLAG_TARED, PHASE_WIPING};
use cabwipe_path_tracker::pattern::{Pattern, PatternParams};
use cabwipe_path_tracker::{Plane, PlaneParams};
use cabwipe_recording::{views, ChannelId, Sink};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};

/// The grids' cells are blocks of this many 1 mm cells a side (2 mm: a 30 cm map in 23 kB).
const BLOCK: usize = 2;

/// What the map needs of the manifest.
#[derive(Debug, Clone)]
pub struct CoverageConfig {
    /// The frame G's name (the grids' `frame_id`).
    pub base: String,
    pub plane: PlaneParams,
    pub pattern: PatternParams,
    pub pad: Pad,
    /// The pad's sample spacing (the stamp, as in the truth's coverage).
    pub spacing: f64,
    /// The force set-point (N, negative) and the band (a share of it).
    pub set_point: f64,
    pub band: f64,
}

/// The map being filled, and its two channels.
pub struct LiveMap {
    c: CoverageConfig,
    plane: Plane,
    frame: Option<Frame>,
    maps: Maps,
    phase: u32,
    points: Vec<Vector2<f64>>,
    travelled: f64,
    last: Option<Vector3<f64>>,
    /// The newest stamped contact state's sample time (ns): the grids' stamp.
    stamp: u64,
    dt: f64,
    /// Contact states between two publications, and those since the last.
    every: u64,
    since: u64,
    passes: ChannelId,
    force: ChannelId,
}

impl LiveMap {
    pub fn open<S: Sink>(c: CoverageConfig, rate_hz: f64, w: &mut S) -> Result<LiveMap> {
        let pattern = Pattern::build(&c.pattern).map_err(anyhow::Error::msg)?;
        let plane = Plane::new(&c.plane).map_err(anyhow::Error::msg)?;
        let coverage = Coverage::new(&pattern, c.spacing, c.pad.radius);
        Ok(LiveMap {
            plane,
            frame: None,
            maps: Maps::new(&coverage, c.pad.radius),
            phase: 0,
            points: Vec::with_capacity(c.pad.layout.len()),
            travelled: 0.0,
            last: None,
            stamp: 0,
            dt: 1.0 / rate_hz,
            every: rate_hz.round().max(1.0) as u64,
            since: 0,
            passes: w.view_channel("/viz/coverage/passes", &views::OCCUPANCY_GRID)?,
            force: w.view_channel("/viz/coverage/force", &views::OCCUPANCY_GRID)?,
            c,
        })
    }

    /// The tracker's phase, for the contact states that follow.
    pub fn status(&mut self, s: &TrackingStatus) {
        self.phase = s.phase;
    }

    /// Stamps one contact state; writes the grids once a second of them.
    pub fn contact<S: Sink>(&mut self, m: &ContactState, now: u64, w: &mut S) -> Result<()> {
        if self.phase != PHASE_WIPING || m.flags & CONTACT_FLAG_TARED == 0 {
            return Ok(());
        }
        let s = Sample::from_contact(0, m, self.dt, self.c.set_point);
        if !s.touching() {
            return Ok(());
        }
        let frame = *self.frame.get_or_insert(Frame::facing(self.plane, &(s.rotation * Vector3::z())));
        self.travelled += self.last.map_or(0.0, |l| (s.position_g - l).norm());
        self.last = Some(s.position_g);
        self.stamp = m.header.source_stamp_ns;
        self.points.clear();
        if cabwipe_coverage::footprint::footprint(&s, &self.c.pad, &frame, &HeightField::default(), &mut self.points)
            .is_some()
        {
            self.maps.stamp(&Cycle {
                run: 0,
                travelled: self.travelled,
                dt: self.dt,
                force: s.pressing(),
                in_band: s.in_band(self.c.band),
                points: &self.points,
            });
        }
        self.since += 1;
        if self.since >= self.every {
            self.since = 0;
            self.write(now, w)?;
        }
        Ok(())
    }

    /// Both grids, as they stand (nothing before the first contact).
    pub fn write<S: Sink>(&mut self, now: u64, w: &mut S) -> Result<()> {
        let stamp = self.stamp;
        if self.last.is_none() {
            return Ok(());
        }
        let g = self.maps.grid;
        let blocks = Blocks::of_size(g, BLOCK);
        let half = g.cell / 2.0;
        let corner = self.plane.to_world(&Vector2::new(g.x0 - half, g.y0 - half));
        let n = self.plane.normal();
        let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[self.plane.e1, self.plane.e2, n]));
        let origin = Isometry3::from_parts(Translation3::from(corner), UnitQuaternion::from_rotation_matrix(&r));
        let info = (blocks.size_and_origin().0 as f32, blocks.nx as u32, blocks.ny as u32);
        let set = self.c.set_point.abs().max(1e-9);
        let maps = &self.maps;
        let mut covered = Vec::with_capacity(BLOCK * BLOCK);
        for (ch, value) in [(self.passes, 0), (self.force, 1)] {
            let data = blocks.each(|cells| {
                covered.clear();
                covered.extend(cells.iter().copied().filter(|&i| maps.covered(i)));
                let v = if covered.is_empty() {
                    -1.0
                } else if value == 0 {
                    covered.iter().map(|&i| maps.passes[i]).max().unwrap_or(0) as f64
                } else {
                    let f = covered.iter().map(|&i| maps.mean_force(i)).sum::<f64>() / covered.len() as f64;
                    50.0 * f / set
                };
                if v < 0.0 {
                    -1
                } else {
                    v.round().min(100.0) as i8
                }
            });
            let base = &self.c.base;
            w.write_view(ch, now, stamp, |c| views::occupancy_grid(c, stamp, base, info, &origin, &data))?;
        }
        Ok(())
    }
}
