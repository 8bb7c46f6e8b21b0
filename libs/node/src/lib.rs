//! The wrapper kit: what a component process is built from, below every component and above the
//! graph description. Ports over iceoryx2 or Unix sockets ([`transport`]), the wait loop and the
//! one-input loop ([`kit`]), statistics ([`stats`]), the lockstep skip reports ([`skips`]), the
//! state a restarted stage resumes from ([`resume`]) and the bench's payload stream ([`payload`]).
//! It reads no manifest: a process hands it the graph, its ports and its rate.

pub mod coverage_view;
pub mod kit;
pub mod payload;
pub mod rendezvous;
pub mod resume;
pub mod skips;
pub mod stats;
pub mod taps;
pub mod transport;
