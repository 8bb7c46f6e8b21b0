//! What the launcher will start: each process of the graph as planned (a built-in component or
//! a user's node, with its command line and restart policy), checked as a whole before anything
//! starts ([`plan`]: CPUs and priority, component names and programs, every input wired to one
//! producer of its type, every component on one host), and the checks on a node's program.

use crate::manifest::{Manifest, Restart};
use anyhow::{bail, Result};
use cabwipe_graph::Component;
use std::path::{Path, PathBuf};

/// What a planned process is: a built-in component, or one of the user's nodes.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    Stage(Component),
    User(std::sync::Arc<crate::nodes::UserNode>),
}

/// A component of the graph as the launcher runs it.
#[derive(Debug, Clone)]
pub struct Planned {
    pub node: Node,
    /// Program and arguments; `None` for the built-in `cabwipe component <stage>`.
    pub command: Option<Vec<String>>,
    pub restart: Restart,
    pub max_restarts: u32,
    pub backoff_ms: u64,
}

impl Planned {
    pub fn name(&self) -> &str {
        match &self.node {
            Node::Stage(c) => c.name(),
            Node::User(u) => u.name(),
        }
    }

    /// The name as a `&'static str` (the launcher's tables are keyed by it).
    pub fn static_name(&self) -> &'static str {
        match &self.node {
            Node::Stage(c) => c.name(),
            Node::User(u) => crate::nodes::intern(u.name()),
        }
    }

    /// The built-in component, if it is one.
    pub fn stage(&self) -> Option<Component> {
        match &self.node {
            Node::Stage(c) => Some(*c),
            Node::User(_) => None,
        }
    }

    /// Whether it is the built-in component `c`.
    pub fn is(&self, c: Component) -> bool {
        self.stage() == Some(c)
    }

    /// The user's node, if it is one.
    pub fn user(&self) -> Option<&crate::nodes::UserNode> {
        match &self.node {
            Node::User(u) => Some(u),
            Node::Stage(_) => None,
        }
    }
}

/// Whether the file has an execute bit (for its owner, group or others).
pub fn executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// The program `name` as the shell would find it on PATH.
pub fn on_path(name: &str) -> Option<PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?).map(|d| d.join(name)).find(|p| p.is_file())
}

/// The checked graph: the enabled components, their wiring verified.
pub fn plan(m: &Manifest) -> Result<Vec<Planned>> {
    let l = &m.raw.launch;
    // SAFETY: sysconf has no preconditions.
    let ncpu = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_CONF) }.max(1) as usize;
    if let Some(c) = l.cpus.iter().find(|c| **c >= ncpu) {
        return Err(m.error("launch", "cpus", format!("CPU {c} does not exist")).into());
    }
    if l.realtime_priority > 99 {
        return Err(m
            .error("launch", "realtime_priority", format!("must be 0–99, got {}", l.realtime_priority))
            .into());
    }
    for name in l.components.keys() {
        if Component::from_name(name).is_none() {
            let known: Vec<&str> = Component::ALL.iter().map(|s| s.name()).collect();
            return Err(m
                .error(
                    "launch.components",
                    name,
                    format!("unknown component `{name}` (components: {})", known.join(", ")),
                )
                .into());
        }
    }
    let mut out = Vec::new();
    for stage in Component::ALL {
        let p = l.components.get(stage.name()).cloned().unwrap_or_default();
        if !p.enabled {
            continue;
        }
        let section = format!("launch.components.{}", stage.name());
        let command = match p.command {
            Some(cmd) if cmd.is_empty() => return Err(m.error(&section, "command", "is empty".into()).into()),
            Some(mut cmd) => {
                let dir = m.path.parent().unwrap_or(Path::new("."));
                let exe =
                    crate::nodes::resolve_program(dir, &cmd[0]).map_err(|why| m.error(&section, "command", why))?;
                cmd[0] = exe.display().to_string();
                Some(cmd)
            }
            None => None,
        };
        // The sim plant is the robot; a UR arm's or a Baxter's bridge that failed (a protective
        // stop, a lost connection, a disabled robot) is not restarted unless the manifest asks:
        // a restart would enable the robot and start motion again by itself.
        let ur_arm = stage == Component::ActuatorBridge
            && matches!(m.raw.actuator_bridge.backend.as_str(), "ur_rtde" | "baxter" | "ros2");
        let restart = if stage == Component::Sim {
            Restart::Never
        } else if ur_arm {
            p.restart.unwrap_or(Restart::Never)
        } else {
            p.restart.unwrap_or(l.restart)
        };
        out.push(Planned {
            node: Node::Stage(stage),
            command,
            restart,
            max_restarts: p.max_restarts.unwrap_or(l.max_restarts),
            backoff_ms: p.backoff_ms.unwrap_or(l.backoff_ms),
        });
    }
    for u in &m.nodes {
        out.push(Planned {
            node: Node::User(std::sync::Arc::new(u.clone())),
            command: Some(u.command.clone()),
            restart: u.restart.unwrap_or(l.restart),
            max_restarts: u.max_restarts.unwrap_or(l.max_restarts),
            backoff_ms: u.backoff_ms.unwrap_or(l.backoff_ms),
        });
    }
    check_wiring(m, &out)?;
    crate::hosts::check(m, &out)?;
    Ok(out)
}

/// Every input has exactly one producer among the planned processes, of the input's type.
fn check_wiring(m: &Manifest, planned: &[Planned]) -> Result<()> {
    let wired: Vec<_> = planned.iter().map(|p| crate::nodes::ports(m, p)).collect();
    for (c, (inputs, _)) in planned.iter().zip(&wired) {
        let section = match c.stage() {
            Some(s) => format!("launch.components.{}", s.name()),
            None => "launch.node".to_string(),
        };
        for (service, ty) in inputs {
            if c.stage().and_then(|s| m.paced_by_device(s)) == Some(service.as_str()) {
                continue;
            }
            let producers: Vec<(&Planned, &String)> = planned
                .iter()
                .zip(&wired)
                .filter_map(|(p, (_, outs))| outs.iter().find(|(s, _)| s == service).map(|(_, t)| (p, t)))
                .collect();
            match producers.as_slice() {
                [] => {
                    return Err(m
                        .error(&section, "", format!("input `{service}` ({ty}) of `{}` has no producer", c.name()))
                        .into())
                }
                [(p, pty)] if *pty != ty => bail!(
                    "{}: input `{service}` of `{}` expects {ty} but `{}` publishes {pty}",
                    m.path.display(),
                    c.name(),
                    p.name()
                ),
                [_] => {}
                many => {
                    let names: Vec<&str> = many.iter().map(|(p, _)| p.name()).collect();
                    return Err(m
                        .error(
                            &section,
                            "",
                            format!("input `{service}` has {} producers ({})", many.len(), names.join(", ")),
                        )
                        .into());
                }
            }
        }
    }
    Ok(())
}
