//! A hop allocates nothing beyond what iceoryx2 itself does: publish and notify
//! ([`Output::send`]), the wait loop's wake-up ([`serve`], on a wait set and on a futex inbox)
//! and the receive ([`Input::drain`]) — counted by a counting global allocator (this thread's
//! allocations only), over a self-loop: each received sample is sent on again, so every
//! iteration is one whole hop. iceoryx2 0.10 allocates on its own — one `Rc` per loaned sample
//! (`ChunkMutInnerSharedState`, also in `send_copy`) and a `Vec` of triggered descriptors per
//! `WaitSet` wait — which its raw API is measured for here, so that a test fails the day our
//! code adds one, or iceoryx2 changes.

use cabwipe_interfaces::RawWrench;
use cabwipe_runtime::{serve, Doorbell, Graph, Inbox, Input, Output, RuntimeError, Wake, Wakeup};
use std::time::Duration;

#[global_allocator]
static A: cabwipe_runtime::allocations::Counting = cabwipe_runtime::allocations::Counting;

use cabwipe_runtime::allocations::count as allocations;

const WARM_UP: u64 = 200;
const COUNTED: u64 = 2000;

/// Runs the self-loop until `WARM_UP + COUNTED` hops; the allocations of the counted ones.
fn hops(graph: &Graph, out: &Output<RawWrench>, input: &Input<RawWrench>, wakeup: Wakeup) -> u64 {
    let (mut n, mut at_start) = (0u64, 0u64);
    out.send(RawWrench::default()).unwrap();
    serve::<RuntimeError>(graph, &[(wakeup, Some(Duration::from_secs(5)))], None, |w| {
        assert_eq!(w, Wake::Data(0), "the loop stalled");
        let mut got = None;
        input.drain(|x| got = Some(x))?;
        let Some(mut x) = got else { return Ok(true) };
        n += 1;
        if n == WARM_UP {
            at_start = allocations();
        }
        if n == WARM_UP + COUNTED {
            return Ok(false);
        }
        x.header.seq += 1;
        out.send(x)?;
        Ok(true)
    })
    .unwrap();
    allocations() - at_start
}

/// iceoryx2's own allocations per `send_copy` and per `WaitSet` wake-up, through its raw API
/// in steady state.
fn iceoryx2_own() -> (u64, u64) {
    use iceoryx2::prelude::*;
    let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
    let name = format!("cwalloc{}x{:?}", std::process::id(), std::thread::current().id()).replace(['(', ')'], "");
    let ps = node.service_builder(&ServiceName::new(&name).unwrap()).publish_subscribe::<u64>().create().unwrap();
    let ev = node.service_builder(&ServiceName::new(&format!("{name}e")).unwrap()).event().create().unwrap();
    let (p, s) = (ps.publisher_builder().create().unwrap(), ps.subscriber_builder().create().unwrap());
    let (n, l) = (ev.notifier_builder().create().unwrap(), ev.listener_builder().create().unwrap());
    let ws = WaitSetBuilder::new().create::<ipc::Service>().unwrap();
    let _g = ws.attach_notification(&l).unwrap();
    let (mut send, mut wait) = (0, 0);
    for i in 0..WARM_UP + COUNTED {
        let a = allocations();
        p.send_copy(i).unwrap();
        let b = allocations();
        n.notify().unwrap();
        ws.wait_and_process_once(|_| CallbackProgression::Continue).unwrap();
        let c = allocations();
        l.try_wait(|_| {}).unwrap();
        while s.receive().unwrap().is_some() {}
        if i >= WARM_UP {
            send += b - a;
            wait += c - b;
        }
    }
    (send / COUNTED, wait / COUNTED)
}

#[test]
fn a_hop_on_a_wait_set_allocates_only_what_iceoryx2_does() {
    let g = Graph::unique();
    let node = g.node("admittance").unwrap();
    let out = Output::<RawWrench>::open(&node, &g, "alloc/loop").unwrap();
    let input = Input::<RawWrench>::open(&node, &g, "alloc/loop").unwrap();
    let n = hops(&g, &out, &input, Wakeup::Listener(input.listener()));
    let (send, wait) = iceoryx2_own();
    assert_eq!(
        n,
        COUNTED * (send + wait),
        "{n} allocations in {COUNTED} hops; iceoryx2's own: {send} per send, {wait} per wait"
    );
}

#[test]
fn a_hop_on_a_futex_inbox_allocates_only_what_iceoryx2_does() {
    let g = Graph::unique();
    let node = g.node("admittance").unwrap();
    let inbox = Inbox::open(&g, "admittance").unwrap();
    let out =
        Output::<RawWrench>::open(&node, &g, "alloc/loop")
            .unwrap()
            .ringing(vec![Doorbell::new(&g, "admittance", 0).unwrap()]);
    let input = Input::<RawWrench>::open(&node, &g, "alloc/loop").unwrap();
    let n = hops(&g, &out, &input, Wakeup::Inbox(&inbox, 0));
    let (send, _) = iceoryx2_own();
    assert_eq!(n, COUNTED * send, "{n} allocations in {COUNTED} hops; iceoryx2's own: {send} per send");
}
