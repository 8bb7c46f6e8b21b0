//! One emulated servo: its control table as bytes, the e-Manual's rules for writing it, what
//! it drives (the velocity its motor is set to), and its Bus Watchdog. The physics behind it
//! (the joint the servo moves) is the caller's: [`Servo::setpoint`] out, [`Servo::sense`] in.

use crate::model::{from_bytes, to_bytes, Model};

/// Why a servo refused an instruction, independent of how each protocol writes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    Instruction,
    Checksum,
    /// An address or length outside the table, or a value out of a register's range.
    Range,
    /// Protocol 1.0: a Goal Position outside the CW/CCW Angle Limits.
    AngleLimit,
    /// Protocol 2.0: a value past a limit register (Goal Velocity past Velocity Limit).
    DataLimit,
    /// Protocol 2.0: a read-only register, or EEPROM with the torque on.
    Access,
}

impl Refusal {
    /// Protocol 1.0's error bits (e-Manual Protocol 1.0, Status Packet).
    pub fn p1_bits(self) -> u8 {
        match self {
            Refusal::Instruction => 0x40,
            Refusal::Checksum => 0x10,
            Refusal::AngleLimit => 0x02,
            Refusal::Range | Refusal::DataLimit | Refusal::Access => 0x08,
        }
    }

    /// Protocol 2.0's error number (e-Manual Protocol 2.0, Status Packet, Error).
    pub fn p2_number(self) -> u8 {
        match self {
            Refusal::Instruction => 0x02,
            Refusal::Checksum => 0x03,
            Refusal::Range => 0x04,
            Refusal::AngleLimit | Refusal::DataLimit => 0x06,
            Refusal::Access => 0x07,
        }
    }
}

/// Gain (1/s) of the emulated position loop (AX-12 joint mode, X-series position mode), and the
/// band (rad) inside which a servo counts as at its goal.
const POSITION_GAIN: f64 = 30.0;
const AT_GOAL: f64 = 0.002;

#[derive(Debug, Clone)]
pub struct Servo {
    pub model: Model,
    mem: Vec<u8>,
    /// REG_WRITE's held write, done on ACTION.
    registered: Option<(u16, Vec<u8>)>,
    /// When the last instruction packet for this servo arrived (s, the host's clock).
    last_instruction_s: f64,
    /// The present position as an angle (rad from the centre), for the position loops.
    angle: f64,
    pub overloaded: bool,
    pub watchdog_trips: u64,
    /// Time from the last instruction to the watchdog stop, the last time it tripped (s).
    pub watchdog_stop_after_s: f64,
}

impl Servo {
    /// A servo with the table's initial values, answering to `id` at `baud`, with its Return
    /// Delay Time set to `return_delay_us`.
    pub fn new(model: Model, id: u8, baud: u32, return_delay_us: u32) -> Servo {
        let mut mem = vec![0u8; model.table_size as usize];
        for r in model.registers {
            mem[r.address as usize..(r.address + r.size) as usize].copy_from_slice(&to_bytes(r.initial, r.size));
        }
        let mut s = Servo {
            model,
            mem,
            registered: None,
            last_instruction_s: 0.0,
            angle: 0.0,
            overloaded: false,
            watchdog_trips: 0,
            watchdog_stop_after_s: 0.0,
        };
        s.set("ID", id as i64);
        s.set("Baud Rate", baud_code(model, baud).unwrap_or(1) as i64);
        s.set("Return Delay Time", (return_delay_us / 2).min(254) as i64);
        s
    }

    pub fn id(&self) -> u8 {
        self.get("ID") as u8
    }

    pub fn get(&self, name: &str) -> i64 {
        let r = self.model.reg(name);
        from_bytes(&self.mem[r.address as usize..(r.address + r.size) as usize])
    }

    /// Sets a register without the write rules (the servo's own doing).
    fn set(&mut self, name: &str, v: i64) {
        let r = self.model.reg(name);
        self.mem[r.address as usize..(r.address + r.size) as usize].copy_from_slice(&to_bytes(v, r.size));
    }

    /// The line rate this servo listens at (its Baud Rate register).
    pub fn baud(&self) -> u32 {
        baud_of(self.model, self.get("Baud Rate") as u8)
    }

    pub fn return_delay_us(&self) -> f64 {
        self.get("Return Delay Time") as f64 * 2.0
    }

    /// Status Return Level: 0 answers PING only, 1 also READ, 2 everything.
    pub fn answers(&self, instruction: u8) -> bool {
        match self.get("Status Return Level") {
            0 => instruction == crate::inst::PING,
            1 => matches!(instruction, crate::inst::PING | crate::inst::READ | crate::inst::SYNC_READ),
            _ => true,
        }
    }

    pub fn heard(&mut self, now_s: f64) {
        self.last_instruction_s = now_s;
    }

    pub fn read(&self, address: u16, len: u16) -> Result<Vec<u8>, Refusal> {
        let end = address as usize + len as usize;
        if len == 0 || end > self.mem.len() {
            return Err(Refusal::Range);
        }
        Ok(self.mem[address as usize..end].to_vec())
    }

    fn torque_on(&self) -> bool {
        self.get("Torque Enable") != 0
    }

    fn watchdog_error(&self) -> bool {
        self.model.has("Bus Watchdog") && self.get("Bus Watchdog") == 0xFF
    }

    /// A WRITE as the e-Manual's rules allow it: whole writable registers, EEPROM only with the
    /// torque off (X-series), goal values read-only in the Bus Watchdog error state, Goal
    /// Velocity within the Velocity Limit, an AX-12's Goal Position within its angle limits.
    pub fn write(&mut self, address: u16, data: &[u8]) -> Result<(), Refusal> {
        let end = address + data.len() as u16;
        if data.is_empty() || end as usize > self.mem.len() {
            return Err(Refusal::Range);
        }
        let mut regs = Vec::new();
        let mut a = address;
        while a < end {
            let r = self.model.registers.iter().find(|r| r.address == a).ok_or(Refusal::Access)?;
            if !r.writable || r.address + r.size > end {
                return Err(Refusal::Access);
            }
            regs.push(*r);
            a += r.size;
        }
        let x = self.model.protocol == 2;
        for r in &regs {
            let v = from_bytes(&data[(r.address - address) as usize..(r.address - address + r.size) as usize]);
            if x && r.address < self.model.ram_start && self.torque_on() {
                return Err(Refusal::Access);
            }
            if self.watchdog_error() && r.name.starts_with("Goal ") {
                return Err(Refusal::Range);
            }
            match r.name {
                "Goal Velocity" if v.abs() > self.get("Velocity Limit") => return Err(Refusal::DataLimit),
                "Goal Position" if !x && (v < self.get("CW Angle Limit") || v > self.get("CCW Angle Limit")) => {
                    return Err(Refusal::AngleLimit)
                }
                "Goal Position" | "CW Angle Limit" | "CCW Angle Limit" if !x && !(0..=1023).contains(&v) => {
                    return Err(Refusal::Range)
                }
                "Moving Speed" if !(0..=2047).contains(&v) => return Err(Refusal::Range),
                "Operating Mode" if ![0, 1, 3, 4, 5, 16].contains(&v) => return Err(Refusal::Range),
                "Bus Watchdog" if !(0..=127).contains(&v) => return Err(Refusal::Range),
                "Torque Enable" if v > 1 => return Err(Refusal::Range),
                "Torque Enable" if v == 1 && self.overloaded => return Err(Refusal::Access),
                "Return Delay Time" if v > 254 => return Err(Refusal::Range),
                _ => {}
            }
        }
        self.mem[address as usize..end as usize].copy_from_slice(data);
        if x && regs.iter().any(|r| r.name == "Torque Enable") && self.torque_on() {
            // Position mode holds where it is when the torque comes on.
            let here = self.get("Present Position");
            self.set("Goal Position", here);
        }
        Ok(())
    }

    pub fn register(&mut self, address: u16, data: &[u8]) -> Result<(), Refusal> {
        self.read(address, data.len() as u16)?;
        self.registered = Some((address, data.to_vec()));
        self.set(self.registered_flag(), 1);
        Ok(())
    }

    /// The register that says a REG_WRITE is held (its name differs between the tables).
    fn registered_flag(&self) -> &'static str {
        if self.model.has("Registered") {
            "Registered"
        } else {
            "Registered Instruction"
        }
    }

    pub fn action(&mut self) -> Result<(), Refusal> {
        let Some((a, d)) = self.registered.take() else { return Ok(()) };
        self.set(self.registered_flag(), 0);
        self.write(a, &d)
    }

    /// The RAM area back to its initial values (Protocol 2.0 REBOOT); errors cleared.
    pub fn reboot(&mut self) {
        for r in self.model.registers.iter().filter(|r| r.address >= self.model.ram_start) {
            self.mem[r.address as usize..(r.address + r.size) as usize].copy_from_slice(&to_bytes(r.initial, r.size));
        }
        self.overloaded = false;
        let here = self.model.counts(self.angle);
        self.set("Present Position", here);
    }

    /// The motor's overload (the tests' fault): the servo reports it and, as its Shutdown
    /// register says by default (overload among its bits), turns its torque off.
    pub fn overload(&mut self) {
        self.overloaded = true;
        self.set("Torque Enable", 0);
        if self.model.has("Hardware Error Status") {
            self.set("Hardware Error Status", 0x20);
        }
    }

    /// The hardware-alarm part of a status: Protocol 1.0's error bits (overload 0x20), or
    /// Protocol 2.0's alert bit.
    pub fn alarm_bits(&self) -> u8 {
        match (self.overloaded, self.model.protocol) {
            (false, _) => 0,
            (true, 1) => 0x20,
            (true, _) => 0x80,
        }
    }

    /// The Bus Watchdog (X-series, torque on): no instruction for longer than its setting →
    /// stop, and the error state (-1).
    pub fn watchdog(&mut self, now_s: f64) {
        if !self.model.has("Bus Watchdog") || !self.torque_on() {
            return;
        }
        let w = self.get("Bus Watchdog");
        if (1..=127).contains(&w) && now_s - self.last_instruction_s > w as f64 * 0.020 {
            self.set("Goal Velocity", 0);
            let here = self.get("Present Position");
            self.set("Goal Position", here);
            self.set("Bus Watchdog", 0xFF);
            self.watchdog_trips += 1;
            self.watchdog_stop_after_s = now_s - self.last_instruction_s;
        }
    }

    /// The velocity (rad/s, the servo's own sense) its motor is driven at now.
    pub fn setpoint(&self) -> f64 {
        if !self.torque_on() || self.overloaded {
            return 0.0;
        }
        let m = self.model;
        if m.protocol == 2 {
            return match self.get("Operating Mode") {
                1 => m.velocity(self.get("Goal Velocity")),
                3 | 4 => {
                    let limit = m.velocity(self.get("Velocity Limit"));
                    toward(m.angle(self.get("Goal Position")) - self.angle, limit)
                }
                _ => 0.0,
            };
        }
        let speed = self.get("Moving Speed");
        if self.get("CW Angle Limit") == 0 && self.get("CCW Angle Limit") == 0 {
            // Wheel mode: 0.1 % of the no-load speed per unit, bit 10 the direction (CW < 0).
            return Model::signed_from_direction_bit(speed) as f64 / 1023.0 * m.no_load_speed;
        }
        // Joint mode: to the goal at the Moving Speed (0: no speed control, as fast as it can).
        let limit = if speed & 0x3FF == 0 { m.no_load_speed } else { m.velocity(speed & 0x3FF) };
        toward(m.angle(self.get("Goal Position")) - self.angle, limit)
    }

    /// The joint's present angle (rad from the centre) and velocity (rad/s) into the Present
    /// registers, in the model's units.
    pub fn sense(&mut self, angle: f64, velocity: f64) {
        self.angle = angle;
        let m = self.model;
        self.set("Present Position", m.counts(angle));
        if m.protocol == 2 {
            self.set("Present Velocity", (velocity / m.rad_s_per_unit).round() as i64);
            let moving = (velocity.abs() > m.velocity(self.get("Moving Threshold"))) as i64;
            self.set("Moving", moving);
        } else {
            let units = (velocity / m.rad_s_per_unit).round() as i64;
            self.set("Present Speed", Model::direction_bit_from_signed(units));
            self.set("Moving", (units != 0) as i64);
        }
    }
}

/// A position loop's velocity: proportional near the goal, at most `limit`.
fn toward(error: f64, limit: f64) -> f64 {
    if error.abs() < AT_GOAL {
        0.0
    } else {
        (error * POSITION_GAIN).clamp(-limit, limit)
    }
}

/// Baud Rate register value for a line rate: AX-12 `2,000,000 / (value + 1)`; X-series the
/// e-Manual's table (0: 9,600 … 3: 1 M … 7: 4.5 M).
pub fn baud_code(model: Model, baud: u32) -> Option<u8> {
    if model.protocol == 1 {
        let v = 2_000_000 / baud.max(1);
        return (v >= 1 && 2_000_000 % baud == 0).then(|| (v - 1) as u8);
    }
    X_BAUDS.iter().position(|b| *b == baud).map(|i| i as u8)
}

const X_BAUDS: [u32; 8] = [9600, 57600, 115200, 1_000_000, 2_000_000, 3_000_000, 4_000_000, 4_500_000];

pub fn baud_of(model: Model, code: u8) -> u32 {
    if model.protocol == 1 {
        2_000_000 / (code as u32 + 1)
    } else {
        X_BAUDS.get(code as usize).copied().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{AX12, XM430};

    #[test]
    fn the_write_rules_are_the_manuals() {
        let mut x = Servo::new(XM430, 3, 1_000_000, 0);
        assert_eq!((x.id(), x.get("Baud Rate"), x.baud()), (3, 3, 1_000_000));
        // Operating Mode (EEPROM) is writable with the torque off, not on.
        x.write(11, &[1]).unwrap();
        x.write(64, &[1]).unwrap();
        assert_eq!(x.write(11, &[3]), Err(Refusal::Access));
        assert_eq!(x.write(132, &[0, 0, 0, 0]), Err(Refusal::Access), "Present Position is read-only");
        assert_eq!(x.write(105, &[0]), Err(Refusal::Access), "half of Goal Velocity");
        // Goal Velocity within ±Velocity Limit (350).
        x.write(104, &to_bytes(-350, 4)).unwrap();
        assert_eq!(x.write(104, &to_bytes(351, 4)), Err(Refusal::DataLimit));
        assert!((x.setpoint() + 350.0 * 0.229 * 2.0 * std::f64::consts::PI / 60.0).abs() < 1e-12);
        // The Bus Watchdog: 5 × 20 ms without an instruction → stopped, error state, goals
        // read-only (Data Range Error) until it is written 0.
        x.write(98, &[5]).unwrap();
        x.heard(1.0);
        x.watchdog(1.099);
        assert_eq!(x.watchdog_trips, 0);
        x.watchdog(1.101);
        assert_eq!((x.watchdog_trips, x.get("Bus Watchdog"), x.setpoint()), (1, 0xFF, 0.0));
        assert_eq!(x.write(104, &to_bytes(50, 4)), Err(Refusal::Range));
        x.write(98, &[0]).unwrap();
        x.write(104, &to_bytes(50, 4)).unwrap();
        assert!(x.setpoint() > 0.0);
        // Overload: torque off, the alert bit, Hardware Error Status bit 5.
        x.overload();
        assert_eq!((x.setpoint(), x.alarm_bits(), x.get("Hardware Error Status")), (0.0, 0x80, 0x20));
        assert_eq!(x.write(64, &[1]), Err(Refusal::Access));
    }

    #[test]
    fn an_ax12_in_joint_mode_goes_to_its_goal_at_its_moving_speed() {
        let mut a = Servo::new(AX12, 1, 1_000_000, 0);
        assert_eq!((a.get("Baud Rate"), a.baud()), (1, 1_000_000));
        a.write(6, &to_bytes(200, 2)).unwrap();
        a.write(8, &to_bytes(800, 2)).unwrap();
        assert_eq!(a.write(30, &to_bytes(900, 2)), Err(Refusal::AngleLimit));
        a.write(24, &[1]).unwrap();
        a.sense(0.0, 0.0);
        // Goal at the CCW limit, Moving Speed 100 units: +100 × 0.111 rpm far from the goal.
        a.write(30, &[to_bytes(800, 2), to_bytes(100, 2)].concat()).unwrap();
        assert!((a.setpoint() - AX12.velocity(100)).abs() < 1e-12);
        // Near the goal it slows down, and stops at it.
        a.sense(AX12.angle(800) - 0.001, 0.0);
        assert_eq!(a.setpoint(), 0.0);
        a.sense(AX12.angle(800) - 0.01, 0.0);
        assert!((a.setpoint() - 0.01 * POSITION_GAIN).abs() < 1e-9);
        // Present Speed keeps the direction in bit 10.
        a.sense(0.0, -AX12.velocity(300));
        assert_eq!(a.get("Present Speed"), 1024 + 300);
        // Wheel mode: both limits 0, the speed a fraction of the no-load speed.
        a.write(6, &to_bytes(0, 2)).unwrap();
        a.write(8, &to_bytes(0, 2)).unwrap();
        a.write(32, &to_bytes(1024 + 512, 2)).unwrap();
        assert!((a.setpoint() + 512.0 / 1023.0 * AX12.no_load_speed).abs() < 1e-12);
        assert_eq!(baud_code(AX12, 57600), None, "2 M / 57,600 is not whole: the AX-12 has 57,142");
        assert_eq!(baud_code(AX12, 1_000_000), Some(1));
        assert_eq!(baud_code(XM430, 57600), Some(1));
    }
}
