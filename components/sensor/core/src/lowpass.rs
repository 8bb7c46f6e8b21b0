//! Signal conditioning shared by every backend: an optional second-order Butterworth low-pass on
//! each of the six wrench axes, run at the control rate after decimation.
//!
//! Designed by the bilinear transform with the cutoff pre-warped, so that the digital filter's
//! −3 dB point is exactly `cutoff_hz`:
//! K = tan(π f_c / f_s), b = K²·[1, 2, 1] / (1 + √2 K + K²),
//! a = [1, 2(K² − 1), 1 − √2 K + K²] / (1 + √2 K + K²).
//! Its delay at low frequency is the analog prototype's group delay, √2 / (2π f_c) — 22.5 ms at
//! 10 Hz, 9.0 ms at 25 Hz — which is what the admittance loop sees added to the force path.

/// One Butterworth section per axis (direct form I).
#[derive(Debug, Clone)]
pub struct LowPass {
    b: [f64; 3],
    a: [f64; 2],
    x: [[f64; 2]; 6],
    y: [[f64; 2]; 6],
    primed: bool,
}

impl LowPass {
    /// `None` when `cutoff_hz` is 0 (no filtering). The caller has checked
    /// 0 < `cutoff_hz` < `sample_hz` / 2.
    pub fn new(cutoff_hz: f64, sample_hz: f64) -> Option<LowPass> {
        if cutoff_hz <= 0.0 {
            return None;
        }
        let k = (std::f64::consts::PI * cutoff_hz / sample_hz).tan();
        let r2 = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + r2 * k + k * k);
        let b0 = k * k * norm;
        Some(LowPass {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - r2 * k + k * k) * norm],
            x: [[0.0; 2]; 6],
            y: [[0.0; 2]; 6],
            primed: false,
        })
    }

    /// The group delay at low frequency (s) of a cutoff.
    pub fn delay_s(cutoff_hz: f64) -> f64 {
        std::f64::consts::SQRT_2 / (2.0 * std::f64::consts::PI * cutoff_hz)
    }

    /// Filters one sample in place. The first sample sets the filter at rest on it (no start-up
    /// transient from zero, which would look like a force step to the tare).
    pub fn apply(&mut self, w: &mut [f64; 6]) {
        if !self.primed {
            self.x = w.map(|v| [v, v]);
            self.y = self.x;
            self.primed = true;
        }
        for i in 0..6 {
            let [x1, x2] = self.x[i];
            let [y1, y2] = self.y[i];
            let x0 = w[i];
            let y0 = self.b[0] * x0 + self.b[1] * x1 + self.b[2] * x2 - self.a[0] * y1 - self.a[1] * y2;
            self.x[i] = [x0, x1];
            self.y[i] = [y0, y1];
            w[i] = y0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Steady-state amplitude of the filtered sinusoid at `f` (after the transient).
    fn gain(f: f64, fc: f64, fs: f64) -> f64 {
        let mut lp = LowPass::new(fc, fs).unwrap();
        lp.apply(&mut [0.0; 6]);
        let n = (fs / f * 40.0) as usize;
        let mut peak: f64 = 0.0;
        for k in 1..n {
            let mut w = [(2.0 * PI * f * k as f64 / fs).sin(); 6];
            lp.apply(&mut w);
            if k > n / 2 {
                peak = peak.max(w[2].abs());
            }
        }
        peak
    }

    #[test]
    fn minus_three_db_at_the_cutoff_unity_at_dc_forty_db_a_decade_above() {
        let (fc, fs) = (10.0, 100.0);
        assert!((gain(fc, fc, fs) - std::f64::consts::FRAC_1_SQRT_2).abs() < 5e-3, "{}", gain(fc, fc, fs));
        assert!((gain(0.1, fc, fs) - 1.0).abs() < 2e-3);
        // A decade above, with fs = 1 kHz so that the warping is small: |H| ≈ 1/100.
        let g = gain(100.0, 10.0, 1000.0);
        assert!(g > 0.007 && g < 0.011, "{g}");
        // A constant goes through unchanged, from the first sample.
        let mut lp = LowPass::new(fc, fs).unwrap();
        for _ in 0..10 {
            let mut w = [3.0, -1.0, 10.0, 0.1, 0.0, -0.2];
            lp.apply(&mut w);
            assert!(w.iter().zip([3.0, -1.0, 10.0, 0.1, 0.0, -0.2]).all(|(a, b)| (a - b).abs() < 1e-12));
        }
        assert!(LowPass::new(0.0, fs).is_none());
    }

    #[test]
    fn the_step_response_is_the_analog_butterworths() {
        // Far below the sample rate the digital filter tracks the analog prototype
        // H(s) = ω²/(s² + √2 ω s + ω²): step response 1 − e^{−ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t).
        let (fc, fs) = (5.0, 20_000.0);
        let w = 2.0 * PI * fc;
        let z = std::f64::consts::FRAC_1_SQRT_2;
        let wd = w * (1.0 - z * z).sqrt();
        let mut lp = LowPass::new(fc, fs).unwrap();
        lp.apply(&mut [0.0; 6]);
        let mut worst: f64 = 0.0;
        for k in 1..8000 {
            let mut s = [1.0; 6];
            lp.apply(&mut s);
            let t = k as f64 / fs;
            let analog = 1.0 - (-z * w * t).exp() * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin());
            worst = worst.max((s[0] - analog).abs());
        }
        assert!(worst < 2e-3, "{worst}");
        assert!((LowPass::delay_s(10.0) - 0.0225).abs() < 1e-4);
    }
}
