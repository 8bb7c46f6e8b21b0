//! A message type named at run time (a user node's `outputs = { x = "RawWrench" }`) to the Rust
//! type: what the launcher's monitor, the recorder and replay open a user node's service with.

/// Runs `$body` with `$T` the interface type named `$ty` (one of [`crate::MESSAGE_TYPES`]),
/// or evaluates `$other` for any other name.
#[macro_export]
macro_rules! with_message_type {
    ($ty:expr, $T:ident => $body:expr, else $other:expr) => {{
        use $crate::__ifc as ifc;
        match $ty {
            "RawWrench" => {
                type $T = ifc::RawWrench;
                $body
            }
            "JointState" => {
                type $T = ifc::JointState;
                $body
            }
            "JointVelocityCommand" => {
                type $T = ifc::JointVelocityCommand;
                $body
            }
            "ContactState" => {
                type $T = ifc::ContactState;
                $body
            }
            "ForceTwist" => {
                type $T = ifc::ForceTwist;
                $body
            }
            "MotionTwist" => {
                type $T = ifc::MotionTwist;
                $body
            }
            "TrackingStatus" => {
                type $T = ifc::TrackingStatus;
                $body
            }
            "SimTruth" => {
                type $T = ifc::SimTruth;
                $body
            }
            "ActuatorStatus" => {
                type $T = ifc::ActuatorStatus;
                $body
            }
            _ => $other,
        }
    }};
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_user_message_type_has_its_rust_type() {
        for ty in crate::MESSAGE_TYPES {
            let name =
                with_message_type!(ty, T => unsafe { <T as cabwipe_runtime::ZeroCopySend>::type_name() }, else "");
            assert_eq!(name, format!("cabwipe/v1/{ty}"));
        }
        assert_eq!(with_message_type!("Wrench", T => std::mem::size_of::<T>(), else 0), 0);
    }
}
