//! The state a restarted or swapped-in stage takes over from its predecessor, typed: each stage
//! owns its struct (`cabwipe_path_tracker::ResumeState`, …); this is the one codec that carries
//! them on the command line (`cabwipe component STAGE --resume JSON`), written by the launcher
//! from the last messages its monitor saw.

use anyhow::{bail, Context, Result};
use cabwipe_frame_transform::ResumeState as FrameTransformResume;
use cabwipe_interfaces::{ContactState, TrackingStatus, CONTACT_FLAG_TARED};
use cabwipe_path_tracker::ResumeState as PathTrackerResume;
use cabwipe_sensor::ReplayResume;
use serde::{Deserialize, Serialize};

use cabwipe_graph::Component;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Resume {
    PathTracker(PathTrackerResume),
    FrameTransform(FrameTransformResume),
    /// The replay backend's position in its recording.
    Sensor(ReplayResume),
}

impl Resume {
    /// What a restarted `stage` takes over, from the last status and tared contact state seen
    /// and the count of raw wrenches published so far.
    pub fn of(
        stage: Component,
        status: Option<&TrackingStatus>,
        contact: Option<&ContactState>,
        wrenches: Option<u64>,
    ) -> Option<Resume> {
        match stage {
            Component::PathTracker => status.map(|s| Resume::PathTracker(PathTrackerResume::of(s))),
            Component::FrameTransform => contact
                .filter(|c| c.flags & CONTACT_FLAG_TARED != 0)
                .map(|c| Resume::FrameTransform(FrameTransformResume { bias: c.bias_f })),
            Component::Sensor => wrenches.map(|played| Resume::Sensor(ReplayResume { played })),
            _ => None,
        }
    }

    /// The stage it is for.
    pub fn stage(&self) -> Component {
        match self {
            Resume::PathTracker(_) => Component::PathTracker,
            Resume::FrameTransform(_) => Component::FrameTransform,
            Resume::Sensor(_) => Component::Sensor,
        }
    }

    pub fn encode(&self) -> String {
        serde_json::to_string(self).expect("plain numbers always serialize")
    }

    /// Decodes `--resume` for `stage`: a value for another stage is an error.
    pub fn decode(text: &str, stage: Component) -> Result<Resume> {
        let r: Resume = serde_json::from_str(text).with_context(|| format!("--resume `{text}`"))?;
        if r.stage() != stage {
            bail!("--resume `{text}` is the state of {}, not of {}", r.stage().name(), stage.name());
        }
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_state_comes_back_bit_for_bit() {
        let states = [
            Resume::PathTracker(PathTrackerResume { phase: 1, theta: 0.1 + 0.2, fault: 0 }),
            Resume::PathTracker(PathTrackerResume { phase: 5, theta: 1e-300, fault: 3 }),
            Resume::FrameTransform(FrameTransformResume { bias: [1.2, -0.8, 2.5, 3e-17, -0.02, f64::MIN_POSITIVE] }),
            Resume::Sensor(ReplayResume { played: u64::MAX }),
        ];
        for s in states {
            let text = s.encode();
            let back = Resume::decode(&text, s.stage()).unwrap();
            assert_eq!(back, s, "{text}");
            // Bit for bit, not only equal as numbers.
            if let (Resume::FrameTransform(a), Resume::FrameTransform(b)) = (back, s) {
                assert!(a.bias.iter().zip(b.bias).all(|(x, y)| x.to_bits() == y.to_bits()));
            }
        }
    }

    #[test]
    fn a_state_for_another_stage_or_garbage_is_refused() {
        let s = Resume::Sensor(ReplayResume { played: 3 }).encode();
        let e = Resume::decode(&s, Component::PathTracker).unwrap_err().to_string();
        assert!(e.contains("state of sensor, not of path_tracker"), "{e}");
        assert!(Resume::decode("phase=1,theta=0.2", Component::PathTracker).is_err());
        assert!(
            Resume::decode(r#"{"path_tracker":{"phase":1,"theta":0.2}}"#, Component::PathTracker).is_err(),
            "fault missing"
        );
        assert!(Resume::decode(r#"{"path_tracker":{"phase":1,"theta":0.2,"fault":0,"x":1}}"#, Component::PathTracker)
            .is_err());
    }

    #[test]
    fn the_launcher_takes_the_state_from_what_it_saw() {
        let st = TrackingStatus { phase: 1, theta_hat: 0.42, fault: 0, ..Default::default() };
        assert_eq!(
            Resume::of(Component::PathTracker, Some(&st), None, None),
            Some(Resume::PathTracker(PathTrackerResume { phase: 1, theta: 0.42, fault: 0 }))
        );
        let mut c = ContactState { bias_f: [1.0, 2.0, 3.0, 0.1, 0.2, 0.3], ..Default::default() };
        assert_eq!(Resume::of(Component::FrameTransform, None, Some(&c), None), None, "not tared yet: no bias");
        c.flags = CONTACT_FLAG_TARED;
        assert_eq!(
            Resume::of(Component::FrameTransform, None, Some(&c), None),
            Some(Resume::FrameTransform(FrameTransformResume { bias: c.bias_f }))
        );
        assert_eq!(Resume::of(Component::IkSolver, Some(&st), Some(&c), Some(3)), None);
    }
}
