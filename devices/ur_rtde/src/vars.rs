//! The RTDE variables this stack uses and their types (RTDE Guide, "Field names and associated
//! types"); a controller emulator answers a setup from this table, a client checks the types
//! the controller returned against it.

use crate::codec::Type;

/// Outputs (controller → client).
const OUTPUTS: [(&str, Type); 12] = [
    ("timestamp", Type::Double),
    ("target_q", Type::Vector6d),
    ("target_qd", Type::Vector6d),
    ("actual_q", Type::Vector6d),
    ("actual_qd", Type::Vector6d),
    ("actual_TCP_pose", Type::Vector6d),
    ("actual_TCP_force", Type::Vector6d),
    ("ft_raw_wrench", Type::Vector6d),
    ("robot_mode", Type::Int32),
    ("safety_mode", Type::Int32),
    ("runtime_state", Type::Uint32),
    ("speed_scaling", Type::Double),
];

/// The general-purpose registers: `input_*_register_N` / `output_*_register_N`, N in 0–47.
const REGISTERS: u32 = 48;

fn register(name: &str, prefix: &str) -> bool {
    name.strip_prefix(prefix).and_then(|n| n.parse::<u32>().ok()).is_some_and(|n| n < REGISTERS)
}

/// The type of an output variable, if the table knows it.
pub fn output(name: &str) -> Option<Type> {
    if let Some((_, t)) = OUTPUTS.iter().find(|(n, _)| *n == name) {
        return Some(*t);
    }
    if register(name, "output_double_register_") {
        return Some(Type::Double);
    }
    if register(name, "output_int_register_") {
        return Some(Type::Int32);
    }
    None
}

/// The type of an input variable (client → controller), if the table knows it.
pub fn input(name: &str) -> Option<Type> {
    if register(name, "input_double_register_") {
        return Some(Type::Double);
    }
    if register(name, "input_int_register_") {
        return Some(Type::Int32);
    }
    match name {
        "speed_slider_mask" => Some(Type::Uint32),
        "speed_slider_fraction" => Some(Type::Double),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_has_what_the_bridge_and_the_sensor_read_and_write() {
        assert_eq!(output("actual_q"), Some(Type::Vector6d));
        assert_eq!(output("ft_raw_wrench"), Some(Type::Vector6d));
        assert_eq!(output("runtime_state"), Some(Type::Uint32));
        assert_eq!(output("output_int_register_3"), Some(Type::Int32));
        assert_eq!(input("input_double_register_5"), Some(Type::Double));
        assert_eq!(input("input_int_register_47"), Some(Type::Int32));
        assert_eq!(input("input_int_register_48"), None);
        assert_eq!(input("input_double_register_x"), None);
        assert_eq!(output("actual_q_typo"), None);
    }
}
