//! The servos' control tables (addresses, sizes, access, initial values) and units, from the
//! e-Manual's AX-12A page ("Control Table of EEPROM Area" / "RAM Area", Present Speed, Moving
//! Speed) and XM430-W350 page (the same tables; Goal Velocity, Bus Watchdog(98)).

use std::f64::consts::PI;

/// One register of a control table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reg {
    pub name: &'static str,
    pub address: u16,
    pub size: u16,
    pub writable: bool,
    pub initial: i64,
}

const fn r(name: &'static str, address: u16, size: u16, initial: i64) -> Reg {
    Reg { name, address, size, writable: false, initial }
}

const fn rw(name: &'static str, address: u16, size: u16, initial: i64) -> Reg {
    Reg { name, address, size, writable: true, initial }
}

/// A servo model: which protocol, its control table, and its units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    pub name: &'static str,
    /// What the servo's Model Number register holds.
    pub number: u16,
    pub protocol: u8,
    pub registers: &'static [Reg],
    /// The first RAM address (EEPROM below it).
    pub ram_start: u16,
    /// The size of the control table the emulator keeps.
    pub table_size: u16,
    /// Position: counts per radian, and the count of the centre (joint zero at the factory).
    pub counts_per_rad: f64,
    pub centre: f64,
    /// The counts the position registers take (the AX-12's 0–1023; the X-series' present
    /// position is a signed multi-turn count in velocity mode).
    pub position_counts: (i64, i64),
    /// Velocity: rad/s per unit.
    pub rad_s_per_unit: f64,
    /// Speed with no speed control (the AX-12's Moving Speed 0 in joint mode): rad/s.
    pub no_load_speed: f64,
}

/// 0.111 rpm per unit (e-Manual AX-12A, Moving Speed), in rad/s.
const AX_SPEED_UNIT: f64 = 0.111 * 2.0 * PI / 60.0;
/// 0.229 rpm per unit (e-Manual XM430-W350, Goal Velocity), in rad/s.
const X_VELOCITY_UNIT: f64 = 0.229 * 2.0 * PI / 60.0;

/// e-Manual AX-12A, "Control Table of EEPROM Area" and "of RAM Area".
const AX12_TABLE: [Reg; 32] = [
    r("Model Number", 0, 2, 12),
    r("Firmware Version", 2, 1, 24),
    rw("ID", 3, 1, 1),
    rw("Baud Rate", 4, 1, 1),
    rw("Return Delay Time", 5, 1, 250),
    rw("CW Angle Limit", 6, 2, 0),
    rw("CCW Angle Limit", 8, 2, 1023),
    rw("Temperature Limit", 11, 1, 70),
    rw("Min Voltage Limit", 12, 1, 60),
    rw("Max Voltage Limit", 13, 1, 140),
    rw("Max Torque", 14, 2, 1023),
    rw("Status Return Level", 16, 1, 2),
    rw("Alarm LED", 17, 1, 36),
    rw("Shutdown", 18, 1, 36),
    rw("Torque Enable", 24, 1, 0),
    rw("LED", 25, 1, 0),
    rw("CW Compliance Margin", 26, 1, 1),
    rw("CCW Compliance Margin", 27, 1, 1),
    rw("CW Compliance Slope", 28, 1, 32),
    rw("CCW Compliance Slope", 29, 1, 32),
    rw("Goal Position", 30, 2, 512),
    rw("Moving Speed", 32, 2, 0),
    rw("Torque Limit", 34, 2, 1023),
    r("Present Position", 36, 2, 512),
    r("Present Speed", 38, 2, 0),
    r("Present Load", 40, 2, 0),
    r("Present Voltage", 42, 1, 111),
    r("Present Temperature", 43, 1, 30),
    r("Registered", 44, 1, 0),
    r("Moving", 46, 1, 0),
    rw("Lock", 47, 1, 0),
    rw("Punch", 48, 2, 32),
];

/// e-Manual XM430-W350, "Control Table of EEPROM Area" and "of RAM Area" (without the
/// indirect addresses).
const XM430_TABLE: [Reg; 52] = [
    r("Model Number", 0, 2, 1020),
    r("Model Information", 2, 4, 0),
    r("Firmware Version", 6, 1, 45),
    rw("ID", 7, 1, 1),
    rw("Baud Rate", 8, 1, 1),
    rw("Return Delay Time", 9, 1, 250),
    rw("Drive Mode", 10, 1, 0),
    rw("Operating Mode", 11, 1, 3),
    rw("Secondary ID", 12, 1, 255),
    rw("Protocol Type", 13, 1, 2),
    rw("Homing Offset", 20, 4, 0),
    rw("Moving Threshold", 24, 4, 10),
    rw("Temperature Limit", 31, 1, 80),
    rw("Max Voltage Limit", 32, 2, 160),
    rw("Min Voltage Limit", 34, 2, 95),
    rw("PWM Limit", 36, 2, 885),
    rw("Current Limit", 38, 2, 1193),
    rw("Acceleration Limit", 40, 4, 32767),
    rw("Velocity Limit", 44, 4, 350),
    rw("Max Position Limit", 48, 4, 4095),
    rw("Min Position Limit", 52, 4, 0),
    rw("Shutdown", 63, 1, 52),
    rw("Torque Enable", 64, 1, 0),
    rw("LED", 65, 1, 0),
    rw("Status Return Level", 68, 1, 2),
    r("Registered Instruction", 69, 1, 0),
    r("Hardware Error Status", 70, 1, 0),
    rw("Velocity I Gain", 76, 2, 1920),
    rw("Velocity P Gain", 78, 2, 100),
    rw("Position D Gain", 80, 2, 0),
    rw("Position I Gain", 82, 2, 0),
    rw("Position P Gain", 84, 2, 800),
    rw("Feedforward 2nd Gain", 88, 2, 0),
    rw("Feedforward 1st Gain", 90, 2, 0),
    rw("Bus Watchdog", 98, 1, 0),
    rw("Goal PWM", 100, 2, 885),
    rw("Goal Current", 102, 2, 1193),
    rw("Goal Velocity", 104, 4, 0),
    rw("Profile Acceleration", 108, 4, 0),
    rw("Profile Velocity", 112, 4, 0),
    rw("Goal Position", 116, 4, 2048),
    r("Realtime Tick", 120, 2, 0),
    r("Moving", 122, 1, 0),
    r("Moving Status", 123, 1, 0),
    r("Present PWM", 124, 2, 0),
    r("Present Current", 126, 2, 0),
    r("Present Velocity", 128, 4, 0),
    r("Present Position", 132, 4, 2048),
    r("Velocity Trajectory", 136, 4, 0),
    r("Position Trajectory", 140, 4, 0),
    r("Present Input Voltage", 144, 2, 120),
    r("Present Temperature", 146, 1, 30),
];

/// e-Manual XL430-W250, "Control Table of EEPROM Area" and "of RAM Area" (without the
/// indirect addresses): the XM430's layout without current control, Present Load for Present
/// Current.
const XL430_TABLE: [Reg; 50] = [
    r("Model Number", 0, 2, 1060),
    r("Model Information", 2, 4, 0),
    r("Firmware Version", 6, 1, 46),
    rw("ID", 7, 1, 1),
    rw("Baud Rate", 8, 1, 1),
    rw("Return Delay Time", 9, 1, 250),
    rw("Drive Mode", 10, 1, 0),
    rw("Operating Mode", 11, 1, 3),
    rw("Secondary ID", 12, 1, 255),
    rw("Protocol Type", 13, 1, 2),
    rw("Homing Offset", 20, 4, 0),
    rw("Moving Threshold", 24, 4, 10),
    rw("Temperature Limit", 31, 1, 72),
    rw("Max Voltage Limit", 32, 2, 140),
    rw("Min Voltage Limit", 34, 2, 60),
    rw("PWM Limit", 36, 2, 885),
    rw("Velocity Limit", 44, 4, 265),
    rw("Max Position Limit", 48, 4, 4095),
    rw("Min Position Limit", 52, 4, 0),
    rw("Startup Configuration", 60, 1, 0),
    rw("Shutdown", 63, 1, 52),
    rw("Torque Enable", 64, 1, 0),
    rw("LED", 65, 1, 0),
    rw("Status Return Level", 68, 1, 2),
    r("Registered Instruction", 69, 1, 0),
    r("Hardware Error Status", 70, 1, 0),
    rw("Velocity I Gain", 76, 2, 1000),
    rw("Velocity P Gain", 78, 2, 100),
    rw("Position D Gain", 80, 2, 4000),
    rw("Position I Gain", 82, 2, 0),
    rw("Position P Gain", 84, 2, 640),
    rw("Feedforward 2nd Gain", 88, 2, 0),
    rw("Feedforward 1st Gain", 90, 2, 0),
    rw("Bus Watchdog", 98, 1, 0),
    rw("Goal PWM", 100, 2, 885),
    rw("Goal Velocity", 104, 4, 0),
    rw("Profile Acceleration", 108, 4, 0),
    rw("Profile Velocity", 112, 4, 0),
    rw("Goal Position", 116, 4, 2048),
    r("Realtime Tick", 120, 2, 0),
    r("Moving", 122, 1, 0),
    r("Moving Status", 123, 1, 0),
    r("Present PWM", 124, 2, 0),
    r("Present Load", 126, 2, 0),
    r("Present Velocity", 128, 4, 0),
    r("Present Position", 132, 4, 2048),
    r("Velocity Trajectory", 136, 4, 0),
    r("Position Trajectory", 140, 4, 0),
    r("Present Input Voltage", 144, 2, 120),
    r("Present Temperature", 146, 1, 30),
];

/// AX-12(A): 0–1023 over 300°, centre 512; Moving Speed 0–1023 (0: no speed control, the
/// no-load 59 rpm); Present Speed with bit 10 the direction; no bus watchdog.
pub const AX12: Model = Model {
    name: "ax12",
    number: 12,
    protocol: 1,
    registers: &AX12_TABLE,
    ram_start: 24,
    table_size: 50,
    counts_per_rad: 1023.0 / (300.0 * PI / 180.0),
    centre: 512.0,
    position_counts: (0, 1023),
    rad_s_per_unit: AX_SPEED_UNIT,
    no_load_speed: 59.0 * 2.0 * PI / 60.0,
};

/// XM430-W350: 4096 counts per revolution, centre 2048; velocity mode (Operating Mode 1),
/// Goal Velocity in 0.229 rpm within ±Velocity Limit(44); Bus Watchdog(98).
pub const XM430: Model = Model {
    name: "xm430",
    number: 1020,
    protocol: 2,
    registers: &XM430_TABLE,
    ram_start: 64,
    table_size: 147,
    counts_per_rad: 4096.0 / (2.0 * PI),
    centre: 2048.0,
    position_counts: (i32::MIN as i64, i32::MAX as i64),
    rad_s_per_unit: X_VELOCITY_UNIT,
    no_load_speed: 46.0 * 2.0 * PI / 60.0,
};

/// XL430-W250: the XM430's units and registers for velocity control (Velocity Limit 265).
pub const XL430: Model = Model {
    name: "xl430",
    number: 1060,
    registers: &XL430_TABLE,
    table_size: 148,
    no_load_speed: 57.0 * 2.0 * PI / 60.0,
    ..XM430
};

pub const MODELS: [Model; 3] = [AX12, XM430, XL430];

pub fn by_name(name: &str) -> Option<Model> {
    MODELS.into_iter().find(|m| m.name == name)
}

pub fn by_number(number: u16) -> Option<Model> {
    MODELS.into_iter().find(|m| m.number == number)
}

impl Model {
    /// The register called `name` (the e-Manual's names). Panics on a name the table lacks:
    /// the names are this crate's constants.
    pub fn reg(&self, name: &str) -> Reg {
        *self
            .registers
            .iter()
            .find(|r| r.name == name)
            .unwrap_or_else(|| panic!("{} has no register `{name}`", self.name))
    }

    pub fn has(&self, name: &str) -> bool {
        self.registers.iter().any(|r| r.name == name)
    }

    /// Joint angle (rad from the servo's centre) of a position count.
    pub fn angle(&self, counts: i64) -> f64 {
        (counts as f64 - self.centre) / self.counts_per_rad
    }

    /// The position count of an angle, within the register's range.
    pub fn counts(&self, angle: f64) -> i64 {
        let (lo, hi) = self.position_counts;
        ((angle * self.counts_per_rad + self.centre).round() as i64).clamp(lo, hi)
    }

    /// A velocity (rad/s) in the register's units, within ±`limit` units.
    pub fn velocity_units(&self, rad_s: f64, limit: i64) -> i64 {
        let u = (rad_s / self.rad_s_per_unit).round();
        (u.clamp(-(limit as f64), limit as f64)) as i64
    }

    pub fn velocity(&self, units: i64) -> f64 {
        units as f64 * self.rad_s_per_unit
    }

    /// The AX-12's Present Speed / Present Load encoding: 0–1023 one way (CCW, positive),
    /// 1024–2047 the other (bit 10 the direction).
    pub fn signed_from_direction_bit(raw: i64) -> i64 {
        if raw & 0x400 != 0 {
            -(raw & 0x3FF)
        } else {
            raw & 0x3FF
        }
    }

    pub fn direction_bit_from_signed(v: i64) -> i64 {
        let m = v.unsigned_abs().min(0x3FF) as i64;
        if v < 0 {
            m | 0x400
        } else {
            m
        }
    }
}

/// Little-endian bytes of `v` in `size` bytes (two's complement), as the control tables hold
/// them.
pub fn to_bytes(v: i64, size: u16) -> Vec<u8> {
    v.to_le_bytes()[..size as usize].to_vec()
}

/// A register's value from its bytes; 4-byte registers are signed (Goal Velocity, Present
/// Position), 1- and 2-byte ones unsigned except `signed` (the X-series' Present Current...).
pub fn from_bytes(b: &[u8]) -> i64 {
    match b.len() {
        1 => b[0] as i64,
        2 => u16::from_le_bytes([b[0], b[1]]) as i64,
        4 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64,
        n => panic!("a register of {n} bytes"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_follow_the_manuals_resolutions() {
        // XM430: a quarter turn is 1024 counts from the centre; 1 rad/s = 9.549 rpm = 41.7 units.
        assert_eq!(XM430.counts(PI / 2.0), 2048 + 1024);
        assert!((XM430.angle(0) + PI).abs() < 1e-12);
        assert_eq!(XM430.velocity_units(1.0, 350), (60.0 / (2.0 * PI) / 0.229_f64).round() as i64);
        assert_eq!(XM430.velocity_units(100.0, 350), 350, "clamped to the velocity limit");
        // AX-12: 300° over 1023 counts, centre 512; 150° is the top of the range.
        // +150° from the centre is 512 + 511.5 counts: past the register's 1023, so 1023.
        assert_eq!(AX12.counts(150.0_f64.to_radians()), 1023);
        assert_eq!(AX12.counts(-150.0_f64.to_radians()), 1, "512 − 511.5, rounded");
        assert_eq!(AX12.counts(-151.0_f64.to_radians()), 0);
        assert_eq!(AX12.counts(0.0), 512);
        assert!((AX12.angle(1023) - (511.0 * 300.0 / 1023.0_f64).to_radians()).abs() < 1e-12);
        assert!((AX12.velocity(1023) - 1023.0 * 0.111 * 2.0 * PI / 60.0).abs() < 1e-12);
        assert_eq!(by_name("ax12"), Some(AX12));
        assert_eq!(by_name("mx28"), None);
        assert_eq!(by_number(1020), Some(XM430));
        // The e-Manual's example: Present Speed 300 is 33.3 rpm CCW; 1024 + 300 the same CW.
        assert_eq!(Model::signed_from_direction_bit(300), 300);
        assert_eq!(Model::signed_from_direction_bit(1024 + 300), -300);
        assert_eq!(Model::direction_bit_from_signed(-300), 1324);
        assert!((AX12.velocity(300) * 60.0 / (2.0 * PI) - 33.3).abs() < 1e-9);
    }

    #[test]
    fn the_tables_are_the_manuals() {
        for m in MODELS {
            // Registers in address order, not overlapping, inside the table.
            for w in m.registers.windows(2) {
                assert!(w[0].address + w[0].size <= w[1].address, "{}: {:?} {:?}", m.name, w[0], w[1]);
            }
            let last = m.registers.last().unwrap();
            assert!(last.address + last.size <= m.table_size);
            assert_eq!(m.reg("Model Number").initial, m.number as i64);
        }
        // Registers the bridge reads in one go are adjacent: Present Velocity + Position on the
        // X-series, Goal Position + Moving Speed and Present Position + Speed on the AX-12.
        assert_eq!(XM430.reg("Present Velocity").address + 4, XM430.reg("Present Position").address);
        assert_eq!(AX12.reg("Goal Position").address + 2, AX12.reg("Moving Speed").address);
        assert_eq!(AX12.reg("Present Position").address + 2, AX12.reg("Present Speed").address);
        assert_eq!((XM430.reg("Bus Watchdog").address, XM430.reg("Goal Velocity").address), (98, 104));
        assert_eq!(to_bytes(-10, 4), vec![0xF6, 0xFF, 0xFF, 0xFF]);
        assert_eq!(from_bytes(&[0xF6, 0xFF, 0xFF, 0xFF]), -10);
        assert_eq!(from_bytes(&[0x00, 0x02]), 512);
    }
}
