//! An emulated controller's RTDE port in real time: a TCP listener, one thread per client
//! running a [`Session`] over the shared [`Controller`], samples sent at the frequency the client
//! asked for (on an absolute schedule). The host keeps the controller's state current (the arm
//! behind it) through the shared handle.

use crate::emulator::{Controller, Session};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub struct Server {
    pub address: SocketAddr,
    pub controller: Arc<Mutex<Controller>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

fn lock(c: &Mutex<Controller>) -> std::sync::MutexGuard<'_, Controller> {
    c.lock().unwrap_or_else(|e| e.into_inner())
}

/// One client until it leaves or the server stops.
fn serve(mut stream: TcpStream, id: u64, ctl: Arc<Mutex<Controller>>, stop: Arc<AtomicBool>) {
    let mut s = Session::new(id);
    let _ = stream.set_nodelay(true);
    let _ = stream.set_read_timeout(Some(Duration::from_millis(1)));
    let mut next_sample: Option<Instant> = None;
    let mut buf = [0u8; 4096];
    while !stop.load(Ordering::Relaxed) {
        match stream.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                let replies = s.feed(&mut lock(&ctl), &buf[..n]);
                for r in replies {
                    if stream.write_all(&r.encode()).is_err() {
                        lock(&ctl).release(id);
                        return;
                    }
                }
            }
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(_) => break,
        }
        match (s.started, s.frequency()) {
            (true, Some(f)) if f > 0.0 => {
                let period = Duration::from_secs_f64(1.0 / f);
                let due = *next_sample.get_or_insert_with(Instant::now);
                if Instant::now() >= due {
                    let p = s.sample(&lock(&ctl));
                    if let Some(p) = p {
                        if stream.write_all(&p.encode()).is_err() {
                            break;
                        }
                    }
                    // An absolute schedule; a late sample is not made up for twice.
                    next_sample = Some((due + period).max(Instant::now() - period));
                }
            }
            _ => next_sample = None,
        }
    }
    lock(&ctl).release(id);
}

impl Server {
    pub fn bind(address: &str, controller: Controller) -> std::io::Result<Server> {
        let listener = TcpListener::bind(address)?;
        listener.set_nonblocking(true)?;
        let address = listener.local_addr()?;
        let controller = Arc::new(Mutex::new(controller));
        let stop = Arc::new(AtomicBool::new(false));
        let (c2, s2) = (controller.clone(), stop.clone());
        let ids = AtomicU64::new(1);
        let thread = std::thread::Builder::new().name("rtde-accept".into()).spawn(move || {
            let mut clients = Vec::new();
            while !s2.load(Ordering::Relaxed) {
                match listener.accept() {
                    Ok((stream, _)) => {
                        let _ = stream.set_nonblocking(false);
                        let id = ids.fetch_add(1, Ordering::Relaxed);
                        let (c3, s3) = (c2.clone(), s2.clone());
                        clients.push(std::thread::spawn(move || serve(stream, id, c3, s3)));
                    }
                    Err(_) => std::thread::sleep(Duration::from_millis(5)),
                }
            }
            for c in clients {
                let _ = c.join();
            }
        })?;
        Ok(Server { address, controller, stop, thread: Some(thread) })
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::client::{Client, ClientError};
    use crate::codec::{Type, Value};

    #[test]
    fn a_client_and_the_emulated_controller_over_loopback() {
        let mut ctl = Controller::default();
        ctl.q = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6];
        let server = Server::bind("127.0.0.1:0", ctl).unwrap();
        let addr = server.address.to_string();
        let t = Duration::from_secs(2);
        let mut c = Client::connect(&addr, t).unwrap();
        assert_eq!(c.version, [5, 11, 0, 0]);
        match c.setup_outputs(125.0, &["actual_q", "actual_joint_magic"]) {
            Err(ClientError::Field { name, why }) => {
                assert_eq!((name.as_str(), why.as_str()), ("actual_joint_magic", "NOT_FOUND"))
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(c.setup_outputs(125.0, &["actual_q", "runtime_state"]).unwrap(), vec![Type::Vector6d, Type::Uint32]);
        c.setup_inputs(&["input_double_register_0", "input_int_register_0"]).unwrap();
        // A second client may not write the first one's inputs.
        let mut d = Client::connect(&addr, t).unwrap();
        match d.setup_inputs(&["input_int_register_0"]) {
            Err(ClientError::Field { why, .. }) => assert_eq!(why, "IN_USE"),
            other => panic!("{other:?}"),
        }
        c.start().unwrap();
        let v = c.sample(Instant::now() + t).unwrap().expect("a sample");
        assert_eq!(v[0], Value::Vector6d([0.1, -0.2, 0.3, -0.4, 0.5, -0.6]));
        // Samples keep coming.
        for _ in 0..25 {
            c.sample(Instant::now() + t).unwrap().expect("a sample");
        }
        c.write(&[Value::Double(0.75), Value::Int32(42)]).unwrap();
        let t0 = Instant::now();
        while lock(&server.controller).int_register(0) != 42 {
            assert!(t0.elapsed() < t, "the inputs never arrived");
            std::thread::sleep(Duration::from_millis(1));
        }
        assert_eq!(lock(&server.controller).double_register(0), 0.75);
        c.pause().unwrap();
        drop(c);
        assert!(matches!(Client::connect("127.0.0.1:1", Duration::from_millis(200)), Err(ClientError::Connect { .. })));
    }
}
