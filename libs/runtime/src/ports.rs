//! Typed ports of a graph's services: [`Output`] (publish, then wake the subscribers) and
//! [`Input`] (a subscriber and the listener a wait set sleeps on, or none when polled), and the
//! one place every service is opened with the graph's quality of service.

use crate::{Doorbell, Graph, RuntimeError, Svc, QOS};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::fmt::Debug;
use std::time::Duration;

/// Publishers a service admits: [`QOS`]'s, except for the ones every component publishes on.
pub(crate) fn max_publishers(service: &str) -> usize {
    use cabwipe_interfaces::services::{COMPONENT_STATS, LOCKSTEP_SKIP};
    if service.starts_with(COMPONENT_STATS) || service == LOCKSTEP_SKIP {
        QOS.max_nodes
    } else {
        QOS.max_publishers
    }
}

pub(crate) fn service_name(service: &str) -> Result<ServiceName, RuntimeError> {
    ServiceName::new(&format!("cabwipe/{service}"))
        .map_err(|e| RuntimeError::service(service, " (not a valid name)", e))
}

fn event_service(
    node: &Node<Svc>,
    graph: &Graph,
    service: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Svc>, RuntimeError> {
    let q = graph.service_qos(service);
    node.service_builder(&service_name(&format!("{service}/event"))?)
        .event()
        .max_notifiers(q.max_notifiers)
        .max_listeners(q.max_listeners)
        .max_nodes(q.max_nodes)
        .open_or_create()
        .map_err(|e| RuntimeError::service(&format!("{service}/event"), "", e))
}

/// A count of the processes that sleep on `service`'s wake-up, read live on each call (an
/// [`Input`] opened with a listener; polled inputs have none): a sender knows from it that a
/// reader is listening, where the service keeps no history for late readers. The service is
/// opened once, here.
pub fn listeners(node: &Node<Svc>, graph: &Graph, service: &str) -> Result<impl Fn() -> usize, RuntimeError> {
    use iceoryx2::service::port_factory::PortFactory;
    let events = event_service(node, graph, service)?;
    Ok(move || events.dynamic_config().number_of_listeners())
}

fn pubsub<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<Svc>,
    graph: &Graph,
    service: &str,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, T, ()>, RuntimeError> {
    let q = graph.service_qos(service);
    node.service_builder(&service_name(service)?)
        .publish_subscribe::<T>()
        .enable_safe_overflow(!q.lossless)
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .subscriber_max_buffer_size(q.buffer)
        .history_size(0)
        .max_nodes(q.max_nodes)
        .open_or_create()
        .map_err(|e| {
            RuntimeError::service(
                service,
                " (a publisher and a subscriber of different message types, or versions, refuse to connect)",
                e,
            )
        })
}

/// A typed output: publish, then wake the subscribers.
pub struct Output<T: Debug + ZeroCopySend + Copy + 'static> {
    service: String,
    factory: iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, T, ()>,
    publisher: Publisher<Svc, T, ()>,
    notifier: Notifier<Svc>,
    /// The inboxes of consumers that sleep on one (see [`Inbox`]), rung after the event.
    doorbells: Vec<Doorbell>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Output<T> {
    /// A publisher on `service`. In a lossless graph it waits while a subscriber's buffer is
    /// full (the subscriber is alive but behind) rather than overwriting its oldest sample.
    pub fn open(node: &Node<Svc>, graph: &Graph, service: &str) -> Result<Self, RuntimeError> {
        let factory = pubsub::<T>(node, graph, service)?;
        let strategy = if graph.lossless {
            iceoryx2::prelude::BackpressureStrategy::RetryUntilDelivered
        } else {
            iceoryx2::prelude::BackpressureStrategy::DiscardData
        };
        let publisher = factory
            .publisher_builder()
            .backpressure_strategy(strategy)
            .create()
            .map_err(|e| RuntimeError::io(service, "create a publisher", e))?;
        let notifier = event_service(node, graph, service)?
            .notifier_builder()
            .create()
            .map_err(|e| RuntimeError::io(service, "create a notifier", e))?;
        Ok(Output { service: service.to_string(), factory, publisher, notifier, doorbells: Vec::new() })
    }

    /// The same output, ringing these inboxes too on every send.
    pub fn ringing(mut self, doorbells: Vec<Doorbell>) -> Self {
        self.doorbells = doorbells;
        self
    }

    /// Subscribers currently connected to the service (samples are not kept for late ones).
    pub fn subscribers(&self) -> usize {
        use iceoryx2::service::port_factory::PortFactory;
        self.factory.dynamic_config().number_of_subscribers()
    }

    pub fn send(&self, value: T) -> Result<(), RuntimeError> {
        self.publisher.send_copy(value).map_err(|e| RuntimeError::io(&self.service, "send", e))?;
        self.notifier.notify().map_err(|e| RuntimeError::io(&self.service, "notify", e))?;
        if !self.doorbells.is_empty() {
            let subscribers = self.subscribers();
            for d in &self.doorbells {
                d.ring(subscribers);
            }
        }
        Ok(())
    }
}

/// A typed input: a subscriber and the listener a [`WaitSet`] sleeps on.
pub struct Input<T: Debug + ZeroCopySend + Copy + 'static> {
    service: String,
    subscriber: Subscriber<Svc, T, ()>,
    listener: Option<Listener<Svc>>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Input<T> {
    pub fn open(node: &Node<Svc>, graph: &Graph, service: &str) -> Result<Self, RuntimeError> {
        let subscriber = pubsub::<T>(node, graph, service)?
            .subscriber_builder()
            .create()
            .map_err(|e| RuntimeError::io(service, "create a subscriber", e))?;
        let listener = event_service(node, graph, service)?
            .listener_builder()
            .create()
            .map_err(|e| RuntimeError::io(service, "create a listener", e))?;
        Ok(Input { service: service.to_string(), subscriber, listener: Some(listener) })
    }

    /// An input without a wake-up listener, for a process that polls on its own schedule (the
    /// launcher's monitor): publishers then have one listener fewer to notify per sample.
    pub fn open_polled(node: &Node<Svc>, graph: &Graph, service: &str) -> Result<Self, RuntimeError> {
        let subscriber = pubsub::<T>(node, graph, service)?
            .subscriber_builder()
            .create()
            .map_err(|e| RuntimeError::io(service, "create a subscriber", e))?;
        Ok(Input { service: service.to_string(), subscriber, listener: None })
    }

    pub fn service(&self) -> &str {
        &self.service
    }

    /// The listener to attach to a wait set.
    ///
    /// # Panics
    /// On an input opened with [`Input::open_polled`], which has none: a programming error.
    pub fn listener(&self) -> &Listener<Svc> {
        self.listener.as_ref().expect("a polled input has no listener")
    }

    /// Sleeps until a publisher notifies, or `timeout` passes (an input opened with
    /// [`Input::open_polled`] just sleeps).
    pub fn wait(&self, timeout: Duration) -> Result<(), RuntimeError> {
        match &self.listener {
            Some(l) => {
                l.timed_wait(|_| {}, timeout).map(|_| ()).map_err(|e| RuntimeError::io(&self.service, "wait", e))
            }
            None => {
                std::thread::sleep(timeout);
                Ok(())
            }
        }
    }

    /// Consumes the pending wake-ups and hands every received sample, oldest first, to `f`.
    pub fn drain(&self, mut f: impl FnMut(T)) -> Result<usize, RuntimeError> {
        if let Some(l) = &self.listener {
            let _ = l.try_wait(|_| {});
        }
        let mut n = 0;
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    n += 1;
                    f(*sample.payload());
                }
                Ok(None) => return Ok(n),
                Err(e) => return Err(RuntimeError::io(&self.service, "receive", e)),
            }
        }
    }
}
