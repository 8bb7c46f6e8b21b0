//! A `HOST:PORT` as the manifest and the command line give one (the live view's address).

use anyhow::{bail, Context, Result};

/// Where the live view listens unless told otherwise: this machine only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// `HOST:PORT` (port 0: any free one) → (host, port), with the error naming the argument.
pub fn parse_addr(s: &str) -> Result<(String, u16)> {
    let (host, port) = s
        .rsplit_once(':')
        .with_context(|| format!("live view address `{s}`: expected HOST:PORT, e.g. {DEFAULT_ADDR}"))?;
    let port: u16 = port.parse().with_context(|| format!("live view address `{s}`: `{port}` is not a port number"))?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host.is_empty() {
        bail!("live view address `{s}`: no host (use 127.0.0.1 for this machine only)");
    }
    if host.parse::<std::net::IpAddr>().is_err() && host != "localhost" {
        bail!("live view address `{s}`: `{host}` is not an IP address");
    }
    Ok((host.to_string(), port))
}

/// Whether `host` reaches this machine only.
pub fn is_loopback(host: &str) -> bool {
    host == "localhost" || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}
