//! `cabwipe`: the command-line entry point. Everything is in the library (`src/lib.rs`).

/// The system allocator, counting its calls: each component reports its heap calls per cycle
/// (the launch summary's `allocations_per_cycle`; one relaxed atomic add per call).
#[global_allocator]
static ALLOCATOR: cabwipe_runtime::allocations::Counting = cabwipe_runtime::allocations::Counting;

fn main() -> std::process::ExitCode {
    cabwipe::cmd::main()
}
