//! What the launcher will start: each process of the graph as planned (a built-in component or
//! a user's node, with its command line and restart policy), and the checks on a node's program.

use crate::manifest::Restart;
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
